"""``Crowd``: the instances of one :class:`SkinData` posed and skinned together, each still the lab's character.

Each instance stays a :class:`SkinnedGameObject` with its joints, its Animator (which keeps its own time, clip and
crossfade) and its pose; the crowd is a ``GameObject`` they are children of. Its ``update`` lets every instance
update (their Animators advance, and leave the sampling to the batch), then samples every instance's clip at its
own time, crossfades it, and computes all joint and skinning matrices in **one** compiled call, parallel across
instances. Its ``draw`` skins every instance on the palette path in one more call, parallel across instances, then
lets each draw as before (which finds its pose computed and its vertices skinned). The instances' pose and vertex
arrays are views into the batch's arrays, so nothing is copied. An instance whose Animator plays what the batch does
not do (a blend space, a layer that is playing) is posed by its Animator on its own that frame, as before.

The batch calls the very kernels one character uses (:func:`~engine.animation.pose_kernels.sample_clip`'s steps,
:func:`~engine.animation.pose_kernels.interpolate_trs`, :func:`~engine.animation.pose_kernels.pose_matrices`,
:func:`~engine.skinning.kernels.run_blend_serial`), so a batch gives, bit for bit, what each instance gives alone.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from engine.animation.animator import Animator
from engine.animation.pose_kernels import frame_pair, interpolate_trs, pose_matrices
from engine.scene.game_object import GameObject
from engine.skinning.kernels import run_blend_serial


@njit(cache=True, fastmath=True, parallel=True)
def crowd_pose(tracks, starts, clip, position, loop, fade_clip, fade_position, fade_loop, fade_weight, active,
               parents, roots, inverse_bind, trs, scratch, local, world, palette):  # pragma: no cover - compiled
    """Every active instance ``i``: its clip ``clip[i]`` (frames ``starts[c]`` to ``starts[c+1]`` of the packed
    ``tracks``) sampled at ``position[i]``, crossfaded from ``fade_clip[i]`` (-1: none) by ``fade_weight[i]``, then
    its local, world and skinning matrices under ``roots[i]`` (``palette[i]``: skin rows, then normal rows). Every
    array a kernel is handed is a whole C-ordered block, as for one character, so the same code runs."""
    for i in prange(clip.shape[0]):
        if not active[i]:
            continue
        c = clip[i]
        f0, f1, alpha = frame_pair(starts[c + 1] - starts[c], position[i], loop[i])  # sample_clip's two steps
        interpolate_trs(tracks[starts[c] + f0], tracks[starts[c] + f1], alpha, trs[i])
        f = fade_clip[i]
        if f >= 0:
            f0, f1, alpha = frame_pair(starts[f + 1] - starts[f], fade_position[i], fade_loop[i])
            interpolate_trs(tracks[starts[f] + f0], tracks[starts[f] + f1], alpha, scratch[i])
            interpolate_trs(scratch[i], trs[i], fade_weight[i], trs[i])
        pose_matrices(trs[i], parents, roots[i], inverse_bind, local[i], world[i], palette[i, 0], palette[i, 1])


@njit(cache=True, fastmath=True, parallel=True)
def crowd_blend(palette, runs, run_joints, run_weights, columns, out, active):  # pragma: no cover - compiled
    """The palette blend of every active instance, instances spread across the cores."""
    for i in prange(palette.shape[0]):
        if active[i]:
            run_blend_serial(palette[i, 0], palette[i, 1], runs, run_joints, run_weights, columns, out[i])


class HostStorage:
    """Where a crowd's vertex array lives by default: ordinary memory (a renderer may hand it GPU-visible memory
    instead, :class:`~engine.rendering.mapped_buffer.MappedVertexStorage`)."""

    def allocate(self, shape: tuple[int, ...]) -> np.ndarray:
        return np.zeros(shape, np.float32)

    def wait(self) -> None:
        """Nothing reads ordinary memory behind the crowd's back."""


class Crowd(GameObject):
    """A group of characters on one ``SkinData`` (:meth:`add` them), updated and drawn as one batch."""

    def __init__(self, data, name: str = "crowd"):
        super().__init__(name)
        self.data = data
        self.storage = HostStorage()
        clips = data.clips
        self._clip_index = {id(c): k for k, c in enumerate(clips)}
        self.tracks = np.ascontiguousarray(np.concatenate([c.packed_tracks for c in clips])) if clips else \
            np.zeros((1, len(data.skeleton), 13))
        self.starts = np.cumsum([0] + [c.num_frames for c in clips]).astype(np.int64)
        self.members: list = []
        self._allocate(0)

    # -- the batch's arrays, and the instances' views of them -------------------------------------------
    def _allocate(self, n: int) -> None:
        joints, vertices = len(self.data.skeleton), len(self.data.vertices)
        self.trs = np.zeros((n, joints, 13))
        self.scratch = np.zeros((n, joints, 13))
        self.local = np.zeros((n, joints, 4, 4))
        self.world = np.zeros((n, joints, 4, 4))
        self.palette = np.zeros((n, 2, joints + 1, 12), np.float32)  # per instance: skin rows, then normal rows
        self.vertices = self.storage.allocate((n, vertices, 8))
        self.roots = np.zeros((n, 4, 4))
        self._root_sources: list = [None] * n  # the world matrix each root row was copied from
        for name in ("clip", "fade_clip"):
            setattr(self, name, np.full(n, -1, np.int64))
        self.times, self.fade_times, self.fade_weight = np.zeros(n), np.zeros(n), np.ones(n)
        self.loop, self.fade_loop, self.active = np.ones(n, np.bool_), np.ones(n, np.bool_), np.zeros(n, np.bool_)
        self.skinned = np.zeros(n, np.bool_)
        for k, character in enumerate(self.members):  # every member on the new arrays, keeping its state
            pose = character.pose
            self.trs[k], self.local[k], self.world[k] = pose.trs, pose.local, pose.world
            self.palette[k], self.vertices[k] = pose.palette_rows.reshape(2, joints + 1, 12), character.vertices
            self._attach(k, character)

    def _attach(self, k: int, character) -> None:
        pose = character.pose
        pose.trs, pose.local, pose.world = self.trs[k], self.local[k], self.world[k]
        pose.palette_rows = self.palette[k].reshape(-1, 12)  # a view: the GPU path still uploads it in one call
        pose._views()
        pose._palette_views()
        pose._pointers = None
        character.vertices = self.vertices[k]
        character.animator.batched = True

    def use_storage(self, storage) -> None:
        """Keep the vertex array in ``storage`` (``allocate(shape)``, and ``wait()`` before each write), e.g. a
        persistently mapped GL buffer the batch skins straight into."""
        self.storage = storage
        self._allocate(len(self.members))

    def add(self, character):
        """Join ``character`` (an instance of this crowd's data) to the batch; it becomes a child of the crowd."""
        self.extend([character])
        return character

    def extend(self, characters: list) -> None:
        """Join several characters at once (the batch's arrays are made once for all of them)."""
        for character in characters:
            if character.data is not self.data:
                raise ValueError(f"{character.name} is an instance of other data: a crowd shares one SkinData")
        self.members.extend(characters)
        self._allocate(len(self.members))
        for character in characters:
            self.add_child(character)

    # -- the frame ------------------------------------------------------------------------------------
    def gather(self) -> int:
        """Each member's clip, time and crossfade, where its Animator left the sampling to the batch; how many.

        The requests are collected into lists and written into the batch's arrays once each (a numpy element
        assignment per field and member cost more than the rest of the frame); a member's root matrix is copied
        only when it is a new one (a root that did not move keeps its cached array)."""
        index, none = self._clip_index, (None, 0.0, True, None, 0.0, True, 1.0)
        requests, active = [], []
        for k, character in enumerate(self.members):
            animator = character.animator
            request = animator.deferred
            if request is None:
                requests.append(none)
                active.append(False)
                continue
            animator.deferred = None
            if id(request[0]) not in index or (request[3] is not None and id(request[3]) not in index):
                animator.apply_pose()  # a clip that is not the data's: posed on its own
                requests.append(none)
                active.append(False)
                continue
            requests.append(request)
            active.append(True)
            world = character.world_matrix
            if world is not self._root_sources[k]:
                self.roots[k], self._root_sources[k] = world, world
        if not requests:
            return 0
        clips, times, loops, fades, fade_times, fade_loops, fade_weights = zip(*requests, strict=True)
        self.active[:] = active
        self.clip[:] = [-1 if c is None else index[id(c)] for c in clips]
        self.fade_clip[:] = [-1 if f is None else index[id(f)] for f in fades]
        self.times[:], self.loop[:], self.fade_times[:] = times, loops, fade_times
        self.fade_loop[:], self.fade_weight[:] = fade_loops, fade_weights
        return sum(active)

    def pose_all(self) -> None:
        """Sample, crossfade and compute the matrices of every member the batch poses, in one call."""
        if not self.members or not self.gather():
            return
        skeleton_pose = self.members[0].pose
        crowd_pose(self.tracks, self.starts, self.clip, self.times, self.loop, self.fade_clip, self.fade_times,
                   self.fade_loop, self.fade_weight, self.active, skeleton_pose.parents, self.roots,
                   skeleton_pose.inverse_bind, self.trs, self.scratch, self.local, self.world, self.palette)
        for k in np.flatnonzero(self.active):
            character = self.members[k]
            character.pose.dirty, character._root_moved = False, False
            character._invalidate_attachments()

    def skin_all(self) -> None:
        """The palette blend of every member on the palette path with the linear blend, in one call."""
        flags = []
        for character in self.members:
            palette = character.skinning_path == "palette" and character.skinning_method == "linear"
            if palette:
                character.computed_pose()  # (posed by the batch, or on its own this frame)
            flags.append(palette)
        self.skinned[:] = flags
        if not any(flags):
            return
        data = self.data
        self.storage.wait()  # (the GPU done reading the last frame's vertices)
        layout = data.blend_runs
        crowd_blend(self.palette, layout.runs, layout.joints, layout.weights, data.bind_columns, self.vertices,
                    self.skinned)
        for k in np.flatnonzero(self.skinned):
            self.members[k].batch_skinned = True

    def update(self, dt: float) -> None:
        super().update(dt)  # every member updates: controllers move them, Animators keep their time
        self.pose_all()

    def draw(self) -> None:
        """Skin the batch, then draw what needs a member's own draw: one with mesh listeners (a renderer), children
        that are not joints, or components besides its Animator (a member the batch skinned, or whose palette the
        instanced draw reads, and that nobody watches has nothing left to do; its per-character statistics are
        then not updated)."""
        self.skin_all()
        for component in self.components:
            if component.enabled:
                component.draw()
        for member in self.children:
            done = getattr(member, "batch_skinned", False) or (
                getattr(member, "skinning_path", "") == "gpu" and member.skinning_method == "linear"
                and not member.pose.dirty and not member._root_moved)  # the shader skins it from the batch's palette
            if done and not member.mesh_listeners and not member._extras_list() and _only_an_animator(member):
                member.batch_skinned = False
                continue
            member.draw()


def _only_an_animator(member) -> bool:
    """Whether the member's components are its Animator alone (or none)."""
    components = member.components
    return not components or (len(components) == 1 and isinstance(components[0], Animator))
