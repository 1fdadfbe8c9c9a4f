"""``Crowd``: the instances of one :class:`SkinData` posed and skinned together, each still the lab's character.

Each instance stays a :class:`SkinnedGameObject` with its joints, its Animator (which keeps its own time, clip and
crossfade) and its pose; the crowd is a ``GameObject`` they are children of. Its ``update``:

- advances the clocks of every *steady* member (one that only plays a clip: no crossfade, no layer playing, no
  other component, nothing attached) in one numpy step: their playbacks are bound to rows of
  :class:`~engine.animation.playback_batch.PlaybackBatch`, so they are not updated one by one. Anything that could
  change that tells the crowd (:meth:`Crowd.touch`): the Animator told to play, seek or trigger, its playback put in
  lab mode, a joint set by hand, a move, a component or child added, another skinning path;
- lets every other member update as before (its Animator advances and leaves the sampling to the batch);
- then samples every member's clip at its own time, crossfades it, and computes all joint and skinning matrices in
  **one** compiled call, parallel across instances.

Its ``draw`` skins every instance on the palette path in one more call, parallel across instances, then lets each
draw that needs to (a steady member on the gpu path has nothing left to do: the instanced draw reads its palette).
The instances' pose, palette and vertex arrays are views into the batch's arrays (which a renderer may place in a
persistently mapped GL buffer), so nothing is copied. An instance whose Animator plays what the batch does not do
(a blend space, a layer that is playing) is posed by its Animator on its own that frame, as before.

The batch calls the very kernels one character uses (:func:`~engine.animation.pose_kernels.sample_clip`'s steps,
:func:`~engine.animation.pose_kernels.interpolate_trs`, :func:`~engine.animation.pose_kernels.pose_matrices`,
:func:`~engine.skinning.kernels.run_blend_serial`) and advances clocks in the same floating-point steps as
:class:`~engine.animation.playback.Playback`, so a batch gives, bit for bit, what each instance gives alone.
"""

from __future__ import annotations

from functools import partial

import numpy as np

from engine.animation.animator import Animator
from engine.animation.playback_batch import PlaybackBatch
from engine.animation.pose_kernels import crowd_pose
from engine.scene.game_object import GameObject
from engine.skinning.kernels import crowd_skin


class HostStorage:
    """Where a crowd's vertex and palette arrays live by default: ordinary memory (a renderer may hand it GPU-visible
    memory instead, :class:`~engine.rendering.mapped_buffer.MappedStorage`)."""

    def allocate(self, shape: tuple[int, ...]) -> np.ndarray:
        return np.zeros(shape, np.float32)

    def wait(self) -> None:
        """Nothing reads ordinary memory behind the crowd's back."""


class Crowd(GameObject):
    """A group of characters on one ``SkinData`` (:meth:`add` them), updated and drawn as one batch.

    A member that only plays a clip (its Animator alone, no crossfade, no layer, nothing attached) is *steady*: its
    clock and playback live in :attr:`playbacks` (one row each) and are advanced for all of them in one numpy step,
    and it is not updated or, on the gpu path, drawn one by one. Whatever could change that (the Animator told to play
    something, a joint set by hand, a move, a component or child, another skinning path) tells the crowd
    (:meth:`touch`), which looks at that member again before the next batch."""

    def __init__(self, data, name: str = "crowd"):
        super().__init__(name)
        self.data = data
        self.storage = HostStorage()
        self.palette_storage = HostStorage()
        clips = data.clips
        self._clip_index = {id(c): k for k, c in enumerate(clips)}
        self.tracks = np.ascontiguousarray(np.concatenate([c.packed_tracks for c in clips])) if clips else \
            np.zeros((1, len(data.skeleton), 13))
        self.starts = np.cumsum([0] + [c.num_frames for c in clips]).astype(np.int64)
        self.members: list = []
        self.playbacks = PlaybackBatch()
        self.playbacks.on_change = lambda row: self.touch(self.members[row])
        self._row: dict[int, int] = {}  # id(member) -> its row in the batch's arrays
        self._touched: dict[int, object] = {}  # members changed since the crowd last looked at them
        self._lists_stale = True
        self._allocate(0)

    # -- the batch's arrays, and the instances' views of them -------------------------------------------
    def _allocate(self, n: int) -> None:
        joints, vertices = len(self.data.skeleton), len(self.data.vertices)
        for character in self.members:  # rows may move: every clock back on its objects until the members settle
            if character.animator is not None:
                character.animator.unbind()
        self.trs = np.zeros((n, joints, 13))
        self.scratch = np.zeros((n, joints, 13))
        self.local = np.zeros((n, joints, 4, 4))
        self.world = np.zeros((n, joints, 4, 4))
        self.palette = self.palette_storage.allocate((n, 2, joints + 1, 12))  # per instance: skin, then normal rows
        self.vertices = self.storage.allocate((n, vertices, 8))
        self.roots = np.zeros((n, 4, 4))
        self._root_sources: list = [None] * n  # the world matrix each root row was copied from
        for name in ("clip", "fade_clip"):
            setattr(self, name, np.full(n, -1, np.int64))
        self.times, self.fade_times, self.fade_weight = np.zeros(n), np.zeros(n), np.ones(n)
        self.loop, self.fade_loop, self.active = np.ones(n, np.bool_), np.ones(n, np.bool_), np.zeros(n, np.bool_)
        self.skinned = np.zeros(n, np.bool_)
        self.steady = np.zeros(n, np.bool_)  # the batch advances its clock; nobody else poses it
        self.palette_path = np.zeros(n, np.bool_)  # linear blend on the palette path (the batch skins it)
        self.gpu_path = np.zeros(n, np.bool_)  # linear blend in the shader (the instanced draw reads its palette)
        self.playbacks.resize(n)
        for k, character in enumerate(self.members):  # every member on the new arrays, keeping its state
            pose = character.pose
            self.trs[k], self.local[k], self.world[k] = pose.trs, pose.local, pose.world
            self.palette[k], self.vertices[k] = pose.palette_rows.reshape(2, joints + 1, 12), character.vertices
            self._attach(k, character)

    def _attach(self, k: int, character) -> None:
        # views: a character on the gpu path still uploads its palette rows in one call
        character.pose.use_arrays(self.trs[k], self.local[k], self.world[k], self.palette[k].reshape(-1, 12))
        character.vertices = self.vertices[k]
        self._row[id(character)] = k
        character.crowd = self
        animator = character.animator
        if animator is not None:
            animator.batched = True
            animator.on_change = partial(self.touch, character)
        self.touch(character)

    def use_storage(self, storage) -> None:
        """Keep the vertex array in ``storage`` (``allocate(shape)``, and ``wait()`` before each write), e.g. a
        persistently mapped GL buffer the batch skins straight into."""
        self.storage = storage
        self._allocate(len(self.members))

    def use_palette_storage(self, storage) -> None:
        """Keep the palettes in ``storage`` (as :meth:`use_storage`): the buffer an instanced draw reads them from."""
        self.palette_storage = storage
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

    def remove(self, character) -> None:
        """Take ``character`` out of the batch and from under the crowd: it keeps its pose, palette and vertices, in
        arrays of its own again, and its Animator poses it on its own from now on."""
        self.remove_child(character)

    def add_child(self, child: GameObject, keep_world: bool = False) -> GameObject:
        self._lists_stale = True
        return super().add_child(child, keep_world)

    def _forget_child(self, child: GameObject) -> None:
        """A child leaves (removed, or moved under another parent); a member also leaves the batch (see
        :meth:`remove`)."""
        super()._forget_child(child)
        self._lists_stale = True
        if any(m is child for m in self.members):
            self._detach(child)

    def _detach(self, character) -> None:
        animator = character.animator
        if animator is not None:
            animator.unbind()
            animator.batched, animator.on_change, animator.deferred = False, None, None
        pose = character.pose
        pose.use_arrays(pose.trs.copy(), pose.local.copy(), pose.world.copy(), pose.palette_rows.copy())
        character.vertices = np.array(character.vertices)
        character.crowd, character.batch_skinned = None, False
        self.members = [m for m in self.members if m is not character]
        self._row = {id(m): k for k, m in enumerate(self.members)}
        self._touched.pop(id(character), None)
        self._allocate(len(self.members))

    # -- which members the batch carries ------------------------------------------------------------
    def touch(self, member) -> None:
        """``member`` changed in a way the batch relies on: look at it again before the next batch."""
        self._touched[id(member)] = member

    def _steady(self, member) -> bool:
        """Whether only a clip plays on ``member`` (one of this crowd's, interpolated; its layers idle, a layer
        starts through :meth:`Animator.trigger`, which tells the crowd), with nothing else to update."""
        animator = member.animator
        if animator is None or not animator.enabled or animator.state is None or animator.fade is not None \
                or animator.playback is None or animator.playback.mode != "interpolated" \
                or any(layer.playing for layer in animator.layers):
            return False
        if member.data.morphs is not None and (member.morphing or any(  # (its morph weights: sampled and applied
                c.morph_weights is not None for c in animator.clips.values())):  # on its own)
            return False
        return id(animator.clips[animator.state]) in self._clip_index and _only_an_animator(member) \
            and not member._extras_list() and not member._joint_component_list() and not member._attachment_list()

    def _settle(self, k: int, member) -> bool:
        """Look at member ``k`` again: steady or not (its playback bound to the batch's row or not), its skinning
        path, its root matrix. Whether it became or stopped being steady."""
        steady, animator = self._steady(member), member.animator
        if steady:
            if animator._batch is not self.playbacks:
                animator.bind(self.playbacks, k)
            self.clip[k], self.fade_clip[k] = self._clip_index[id(animator.clips[animator.state])], -1
            self.fade_weight[k] = 1.0  # (again after the crowd grew into new arrays)
        elif animator is not None:
            animator.unbind()
        self._paths(k, member)
        self._copy_root(k, member)
        changed = steady != self.steady[k]
        self.steady[k] = steady
        return changed

    def _paths(self, k: int, member) -> None:
        linear = member.skinning_method == "linear" and not member.morphing
        self.palette_path[k] = linear and member.skinning_path == "palette"
        self.gpu_path[k] = linear and member.skinning_path == "gpu"

    def _copy_root(self, k: int, member) -> None:
        world = member.world_matrix
        if world is not self._root_sources[k]:
            self.roots[k], self._root_sources[k] = world, world

    def _settle_touched(self) -> list:
        """Settle every member touched since last time and every member not steady (which may have become so);
        the touched members."""
        touched = list(self._touched.values())
        self._touched.clear()
        rows = set(self._loose_rows) | {self._row[id(m)] for m in touched}
        if any([self._settle(k, self.members[k]) for k in sorted(rows)]):
            self._lists_stale = True
        return touched

    def _lists(self) -> None:
        """The children updated one by one (all but the steady members), and those drawn one by one (all but the
        steady members the instanced draw reads)."""
        steady = {id(m) for m, s in zip(self.members, self.steady, strict=True) if s}
        gpu = {id(m) for m, s, g in zip(self.members, self.steady, self.gpu_path, strict=True) if s and g}
        self._updated = [c for c in self.children if id(c) not in steady]
        self._loose_rows = [k for k in range(len(self.members)) if not self.steady[k]]
        self._drawn = [c for c in self.children if id(c) not in gpu]
        self._lists_stale = False

    def world_positions(self) -> np.ndarray:
        """(N,3) every member's world position: the root rows the batch posed them under (a member posed on its own
        reads its own)."""
        out = self.roots[:, :3, 3].copy()
        for k in np.flatnonzero(~self.active):
            out[k] = self.members[k].world_position
        for member in self._touched.values():  # (moved since the batch posed it)
            out[self._row[id(member)]] = member.world_position
        return out

    # -- the frame ------------------------------------------------------------------------------------
    def gather(self) -> int:
        """The steady members' clip positions from :attr:`playbacks`; every other member's clip, time and crossfade,
        where its Animator left the sampling to the batch; how many the batch poses.

        The requests are collected into lists and written into the batch's arrays once each; a member's root matrix
        is copied only when it is a new one (a root that did not move keeps its cached array)."""
        steady, playbacks = self.steady, self.playbacks
        self.times[steady] = playbacks.time[steady] * playbacks.fps[steady]  # Playback.frame_position, interpolated
        self.loop[steady] = playbacks.loop[steady]
        self.active[:] = steady
        index, none = self._clip_index, (None, 0.0, True, None, 0.0, True, 1.0)
        rows, requests, active = self._loose_rows, [], []
        for k in rows:
            character = self.members[k]
            animator = character.animator
            request = animator.deferred if animator is not None else None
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
            self._copy_root(k, character)
        if requests:
            clips, times, loops, fades, fade_times, fade_loops, fade_weights = zip(*requests, strict=True)
            self.active[rows] = active
            self.clip[rows] = [-1 if c is None else index[id(c)] for c in clips]
            self.fade_clip[rows] = [-1 if f is None else index[id(f)] for f in fades]
            self.times[rows], self.loop[rows], self.fade_times[rows] = times, loops, fade_times
            self.fade_loop[rows], self.fade_weight[rows] = fade_loops, fade_weights
        return int(np.count_nonzero(self.active))

    def pose_all(self, settled: list | None = None) -> None:
        """Sample, crossfade and compute the matrices of every member the batch poses, in one call. ``settled``: the
        members looked at again this frame (their pose and root flags are cleared with the others')."""
        if not self.members:
            return
        if self._lists_stale:
            self._lists()
        for member in self._touched.values():  # moved since they were settled (by a controller this frame)
            self._copy_root(self._row[id(member)], member)
        if not self.gather():
            return
        skeleton_pose = self.members[0].pose
        crowd_pose(self.tracks, self.starts, self.clip, self.times, self.loop, self.fade_clip, self.fade_times,
                   self.fade_loop, self.fade_weight, self.active, skeleton_pose.parents, self.roots,
                   skeleton_pose.inverse_bind, self.trs, self.scratch, self.local, self.world, self.palette)
        posed = [self.members[k] for k in self._loose_rows if self.active[k]]
        for character in [*posed, *(settled or ()), *self._touched.values()]:
            if self.active[self._row[id(character)]]:
                character.pose.dirty, character._root_moved = False, False
                character._invalidate_attachments()

    def skin_all(self) -> None:
        """The palette blend of every member on the palette path with the linear blend, in one call."""
        for member in self._touched.values():  # (a path changed since the update)
            self._paths(self._row[id(member)], member)
        if not self.palette_path.any():
            return
        rows = np.flatnonzero(self.palette_path)
        for k in rows:
            character = self.members[k]
            if not self.steady[k] or id(character) in self._touched:
                character.computed_pose()  # (posed by the batch, or on its own this frame)
        self.skinned[:] = self.palette_path
        data = self.data
        self.storage.wait()  # (the GPU done reading the last frame's vertices)
        layout = data.blend_runs
        crowd_skin(self.palette, layout, data.joints, data.weights, data.bind_columns, self.vertices, self.skinned)
        for k in rows:
            self.members[k].batch_skinned = True

    def update(self, dt: float) -> None:
        """The crowd's components; the steady members' clocks in one step; every other child's own update
        (controllers move them, Animators keep their time); then the batch's pose."""
        self.palette_storage.wait()  # (the GPU done reading the last frame's palettes: members may pose from now on)
        for component in self.components:
            if component.enabled:
                component.update(dt)
        if self._lists_stale:
            self._lists()
        settled = self._settle_touched() if self.members else []
        if self._lists_stale:
            self._lists()
        self.playbacks.advance(dt, self.steady)
        for child in self._updated:
            child.update(dt)
        self.pose_all(settled)

    def draw(self) -> None:
        """Skin the batch, then draw what needs a member's own draw: one with mesh listeners (a renderer), children
        that are not joints, or components besides its Animator (a member the batch skinned, or whose palette the
        instanced draw reads, and that nobody watches has nothing left to do; its per-character statistics are
        then not updated)."""
        self.skin_all()
        for component in self.components:
            if component.enabled:
                component.draw()
        if self._lists_stale:
            self._lists()
        drawn = self._drawn
        late = [m for m in self._touched.values() if self.steady[self._row[id(m)]] and self.gpu_path[self._row[id(m)]]]
        for member in (drawn + late) if late else drawn:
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
