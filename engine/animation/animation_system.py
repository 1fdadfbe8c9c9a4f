"""``AnimationSystem``: every :class:`~engine.animation.animator.Animator` of a scene, posed in one compiled call.

It runs after the movement (the controllers set each Animator's ``speed``) and before the foot IK and the looks,
which read the poses it leaves. Each Animator advances its own clocks (the base clip or the blend space's phase,
the crossfade, the layers and their events: :meth:`~engine.animation.animator.Animator.advance`) and says what it
would sample (:meth:`~engine.animation.animator.Animator.pose_steps`); then, for the characters of one
:class:`~engine.skinning.skin_data.SkinData`, :func:`~engine.animation.pose_kernels.animate_poses` samples and blends
them (a blend space's two clips, the crossfade, the upper-body layer under its mask) and computes every joint's
matrices, characters across the cores, with the very kernels one character's pose uses. The characters' poses are
views into the system's arrays. An Animator playing a clip that is not its data's is posed by its own
``apply_pose``; the members of a :class:`~engine.skinning.crowd.Crowd` are left to the crowd.
"""

from __future__ import annotations

import numpy as np

from engine.animation.animator import Animator
from engine.animation.layers import PLAYING
from engine.animation.pose_kernels import advance_locomotion, animate_poses
from engine.scene.component import STRUCTURE
from engine.scene.game_object import world_matrices
from engine.scene.system import System

LAYERS = 2  # layers per character the batch blends (more: that character is posed by its own Animator)
BATCH_FROM = 4  # characters of one data from which the batch pays for its arrays and threads (fewer: one by one)


class PoseGroup:
    """The Animators of the characters of one data, and their poses as rows of the group's arrays."""

    def __init__(self, animators: list):
        self.animators = animators
        characters = [a.owner for a in animators]
        data = characters[0].data
        clips = data.clips
        self.clip_index = {id(c): k for k, c in enumerate(clips)}
        joints = len(data.skeleton)
        self.tracks = np.ascontiguousarray(np.concatenate([c.packed_tracks for c in clips])) if clips else \
            np.zeros((1, joints, 13))
        self.starts = np.cumsum([0] + [c.num_frames for c in clips]).astype(np.int64)
        n = len(animators)
        self.trs = np.array([c.pose.trs for c in characters])
        self.scratch = np.zeros_like(self.trs)
        self.local = np.array([c.pose.local for c in characters])
        self.world = np.array([c.pose.world for c in characters])
        self.palette = np.array([c.pose.palette_rows.reshape(2, joints + 1, 12) for c in characters], np.float32)
        for k, character in enumerate(characters):
            character.pose.use_arrays(self.trs[k], self.local[k], self.world[k], self.palette[k].reshape(-1, 12),
                                      self, k)
        self.roots = np.zeros((n, 4, 4))
        self.base = (np.full(n, -1, np.int64), np.zeros(n), np.ones(n, np.bool_))
        self.second = (np.full(n, -1, np.int64), np.zeros(n), np.zeros(n))
        self.fade = (np.full(n, -1, np.int64), np.zeros(n), np.ones(n, np.bool_), np.zeros(n))
        self.layers = (np.full((n, LAYERS), -1, np.int64), np.zeros((n, LAYERS)), np.zeros((n, LAYERS, joints)))
        self.active = np.zeros(n, np.bool_)
        self.speed, self.phase = np.zeros(n), np.zeros(n)
        self.known = [0] * n  # the id of the blend space each row's arrays hold (0: none yet)
        self.values = np.zeros((n, 0))
        self.parents, self.inverse_bind = characters[0].pose.parents, characters[0].pose.inverse_bind
        self._spaces_ours: dict[int, tuple] = {}  # by id: (the blend space, whether its clips are this data's)
        self._quiet_key: tuple = (-1, -1)
        self._quiet_lists: tuple[list[int], list[int]] = ([], [])

    def _step_quiet(self, dt: float, quiet: list[int]) -> None:
        """Every blend space playing alone advanced and its two clips chosen in one compiled call; only each
        Animator's clock and phase are written back."""
        self._locomotion_rows(quiet)
        rows = np.array(quiet, np.int64)
        animators = [self.animators[k] for k in quiet]
        self.speed[rows] = [a.parameters["speed"] for a in animators]
        self.phase[rows] = [a.locomotion.phase for a in animators]
        advance_locomotion(dt, rows, self.phase, self.speed, self.values, self.durations, self.loco_counts,
                           self.loco_clips, self.loco_frames, self.base[0], self.base[1], *self.second)
        self.base[2][rows], self.fade[0][rows], self.layers[0][rows] = True, -1, -1
        self.active[rows] = True
        for animator, phase in zip(animators, self.phase[rows].tolist(), strict=True):
            animator._time += dt
            animator.locomotion.phase = phase
            animator.deferred = None

    def release(self) -> None:
        """Every pose back in arrays of its own, as it stands."""
        for animator in self.animators:
            pose = animator.owner.pose
            pose.use_arrays(pose.trs.copy(), pose.local.copy(), pose.world.copy(), pose.palette_rows.copy())

    def _write(self, k: int, steps: tuple) -> bool:
        """Row ``k``'s arrays from an Animator's :meth:`~Animator.pose_steps`; False if it has more layers than
        the batch blends."""
        base, second, fade, layers = steps
        if len(layers) > LAYERS:
            return False
        for arrays, values, empty in ((self.base, base, (-1, 0.0, True)), (self.second, second, (-1, 0.0, 0.0)),
                                      (self.fade, fade, (-1, 0.0, True, 0.0))):
            for array, value in zip(arrays, values if values is not None else empty, strict=True):
                array[k] = value
        clip, position, weights = self.layers
        clip[k] = -1
        for slot, (c, frame, w) in enumerate(layers):
            clip[k, slot], position[k, slot], weights[k, slot] = c, frame, w
        return True

    def _locomotion_rows(self, rows: list[int]) -> None:
        """The blend spaces of ``rows`` as arrays (their points' values, clips' durations, indices and frames), again
        for a row whose blend space is a new one."""
        animators, known = self.animators, self.known
        new = [k for k in rows if known[k] != id(animators[k].locomotion)]  # (most rows: the space they had)
        if not new:
            return
        widest = max(len(animators[k].locomotion.points) for k in new)
        if widest > self.values.shape[1]:
            n = len(animators)
            self.values, self.durations = np.zeros((n, widest)), np.ones((n, widest))
            self.loco_clips, self.loco_frames = np.zeros((n, widest), np.int64), np.zeros((n, widest))
            self.loco_counts, self.known[:] = np.zeros(n, np.int64), [0] * n
            new = rows
        for k in new:
            space = animators[k].locomotion
            points = space.points
            count = len(points)
            self.values[k, :count] = space.values
            self.durations[k, :count] = [p.duration for p in points]
            self.loco_clips[k, :count] = [self.clip_index.get(id(p.clip), -1) for p in points]
            self.loco_frames[k, :count] = [p.clip.num_frames for p in points]
            self.loco_counts[k], self.known[k] = count, id(space)

    def _quiet(self, animator) -> bool:
        """Whether ``animator`` plays its blend space alone (no clip, crossfade or layer; nobody listening for
        changes), on clips of this data: then its step is :func:`advance_locomotion`'s."""
        space = animator.locomotion
        if animator.state is not None or space is None or animator.fade is not None or \
                animator.on_change is not None or animator._batch is not None:
            return False
        for layer in animator.layers:  # (a loop: quicker than any() over a generator, for a thousand a step)
            if layer.clip is not None:
                return False
        known = self._spaces_ours.get(id(space))  # (whether a blend space's clips are this data's: asked once each)
        if known is None or known[0] is not space:
            known = self._spaces_ours[id(space)] = (space, all(id(p.clip) in self.clip_index for p in space.points))
        return known[1]

    def _listed(self) -> tuple[list[int], list[int]]:
        """The rows whose Animators play their blend space alone (:meth:`_quiet`), and the others: listed again only
        when what any Animator or layer plays changed (:data:`~engine.animation.layers.PLAYING`) or the scene's
        structure did."""
        key = (PLAYING[0], STRUCTURE[0])
        if self._quiet_key != key:
            quiet = [k for k, animator in enumerate(self.animators) if animator._enabled and self._quiet(animator)]
            loud = sorted(set(range(len(self.animators))) - set(quiet))
            self._quiet_lists, self._quiet_key = (quiet, loud), key
        return self._quiet_lists

    def step(self, dt: float) -> None:
        quiet, loud = self._listed()
        if quiet:
            self._step_quiet(dt, quiet)
        for k in loud:
            animator = self.animators[k]
            animator.advance(dt)
            steps = animator.pose_steps(self.clip_index) if animator.enabled else None
            self.active[k] = steps is not None and self._write(k, steps)
            animator.deferred = None
            if not self.active[k]:
                animator.apply_pose()
                animator.finish_fade()
                continue
            animator._changed()
        self.roots[:] = world_matrices([a.owner for a in self.animators])
        if self.active.any():
            animate_poses(self.tracks, self.starts, *self.base, *self.second, *self.fade, *self.layers, self.active,
                          self.parents, self.roots, self.inverse_bind, self.trs, self.scratch, self.local, self.world,
                          self.palette)
        morphs = self.animators[0].owner.data.morphs is not None
        animators = self.animators
        for k in np.flatnonzero(self.active).tolist():
            animator = animators[k]
            character = animator.owner
            if morphs:  # (their weights, per character: a face's few numbers)
                animator.apply_morphs()
            character.pose.dirty, character._root_moved = False, False
            if character._attachments is None or character._attachments:  # (none hang from its joints: no one to tell)
                character._invalidate_attachments()
            if animator.fade is not None:
                animator.finish_fade()


class AnimationSystem(System):
    kind = Animator
    name = "animation"

    def __init__(self):
        super().__init__()
        self.groups: list[PoseGroup] = []

    def claims(self, component) -> bool:
        """Every Animator on a character's root but those of a :class:`~engine.skinning.crowd.Crowd`'s members (the
        crowd steps them)."""
        owner = component.owner
        return type(component) is Animator and getattr(owner, "is_root", False) and \
            getattr(owner, "crowd", None) is None

    def adopt(self, members: list) -> None:
        for group in self.groups:
            group.release()
        by_data: dict[int, list] = {}
        for animator in members:
            by_data.setdefault(id(animator.owner.data), []).append(animator)
        self.groups = [PoseGroup(animators) for animators in by_data.values()]
        self.members = members

    def step_batch(self, members: list, dt: float) -> None:
        if len(members) != len(self.members):  # some are disabled: all stepped one by one this step
            self.step_each(members, dt)
            return
        for group in self.groups:
            if len(group.animators) >= BATCH_FROM:
                group.step(dt)
            else:
                self.step_each(group.animators, dt)
