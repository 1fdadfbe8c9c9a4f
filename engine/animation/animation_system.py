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
from engine.animation.layers import CHANGED, PLAYING
from engine.animation.pose_kernels import advance_locomotion, animate_poses
from engine.scene.component import STRUCTURE
from engine.scene.game_object import world_matrices
from engine.scene.system import System

LAYERS = 2  # layers per character the batch blends (more: that character is posed by its own Animator)
BATCH_FROM = 4  # characters of one data from which the batch pays for its arrays and threads (fewer: one by one)


class QuietRows:
    """The rows of a PoseGroup whose Animators play their blend space alone, as the group last listed them: the
    rows, their Animators, characters, poses, and the characters with something hanging from a joint to tell."""

    def __init__(self, group, rows: np.ndarray):
        self.rows = rows
        self.animators = [group.animators[k] for k in rows.tolist()]
        self.characters = [group.owners[k] for k in rows.tolist()]
        self.poses = [c.pose for c in self.characters]
        self.told = [c for c in self.characters if c._attachments is None or c._attachments]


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
        self.owners = characters
        self.index = {id(a): k for k, a in enumerate(animators)}
        self.clock = np.zeros(n)  # a quiet row's Animator's clock (it keeps it here while quiet, as its phase)
        self.quiet = np.zeros(n, np.bool_)  # the rows whose Animators play their blend space alone
        self._kept_spaces: list = [None] * n  # the blend space each quiet row keeps its phase for
        self._listed_at = -1  # the scene's structure count when every row was last asked
        self._seen = -1  # PLAYING when it last looked at what changed
        for k, animator in enumerate(animators):  # (every Animator's speed parameter is its row of self.speed)
            animator.parameters.keep_speed_in(self.speed, k)
        self._quiet_lists: tuple[QuietRows, list[int]] = (QuietRows(self, np.zeros(0, np.int64)), list(range(n)))

    def _step_quiet(self, dt: float, quiet: QuietRows) -> None:
        """Every blend space playing alone advanced and its two clips chosen in one compiled call; only each
        Animator's clock and phase are written back."""
        rows = quiet.rows  # (their speeds are kept in self.speed: a system has written them there)
        advance_locomotion(dt, rows, self.phase, self.speed, self.values, self.durations, self.loco_counts,
                           self.loco_clips, self.loco_frames, self.base[0], self.base[1], *self.second)
        self.base[2][rows], self.fade[0][rows], self.layers[0][rows] = True, -1, -1
        self.active[rows] = True
        self.clock[rows] += dt  # (their clocks and phases are these rows while they are quiet)

    def release(self) -> None:
        """Every pose back in arrays of its own, as it stands (and every clock and phase kept here)."""
        for k in np.flatnonzero(self.quiet).tolist():
            self._set_quiet(k, False)
        for animator in self.animators:
            animator.parameters.keep_speed_here()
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

    def _set_quiet(self, k: int, quiet: bool) -> None:
        """Row ``k`` quiet (its Animator's clock and blend space's phase kept in the group's rows) or not (back in
        the objects)."""
        animator, kept = self.animators[k], self._kept_spaces[k]
        if kept is not None:
            kept.keep_phase_here()
            animator.keep_time_here()
            self._kept_spaces[k] = None
        self.quiet[k] = quiet
        if quiet:
            animator.keep_time_in(self.clock, k)
            animator.locomotion.keep_phase_in(self.phase, k)
            self._kept_spaces[k] = animator.locomotion
            animator.deferred = None  # (nothing is left to a Crowd while the batch steps it)

    def _listed(self) -> tuple[QuietRows, list[int]]:
        """The rows whose Animators play their blend space alone (:meth:`_quiet`), and the others. Every row is
        asked when the scene's structure changed; otherwise only those whose playing changed since
        (:data:`~engine.animation.layers.CHANGED`)."""
        changed = False
        if self._listed_at != STRUCTURE[0]:
            for k, animator in enumerate(self.animators):
                CHANGED.discard(animator)
                self._set_quiet(k, animator._enabled and self._quiet(animator))
            self._listed_at, changed, self._seen = STRUCTURE[0], True, PLAYING[0]
        elif self._seen != PLAYING[0] and len(CHANGED):  # (something changed since the group last looked)
            self._seen = PLAYING[0]
            index, animators = self.index, self.animators
            for animator in list(CHANGED):
                k = index.get(id(animator), -1)
                if k < 0 or animators[k] is not animator:
                    continue
                CHANGED.discard(animator)
                quiet = animator._enabled and self._quiet(animator)
                if quiet != self.quiet[k] or (quiet and self._kept_spaces[k] is not animator.locomotion):
                    self._set_quiet(k, quiet)
                    changed = True
        if changed:
            rows = np.flatnonzero(self.quiet)
            self._locomotion_rows(rows.tolist())
            self._quiet_lists = (QuietRows(self, rows), np.flatnonzero(~self.quiet).tolist())
        return self._quiet_lists

    def step(self, dt: float) -> None:
        quiet, loud = self._listed()
        if len(quiet.rows):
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
        self.roots[:] = world_matrices(self.owners)
        if self.active.any():
            animate_poses(self.tracks, self.starts, *self.base, *self.second, *self.fade, *self.layers, self.active,
                          self.parents, self.roots, self.inverse_bind, self.trs, self.scratch, self.local, self.world,
                          self.palette)
        morphs = self.animators[0].owner.data.morphs is not None
        animators = self.animators
        if morphs:
            others = np.flatnonzero(self.active).tolist()
        else:  # (the quiet ones' poses are made: as each row of the batch, in a few plain loops)
            for pose in quiet.poses:
                pose.dirty = False
            for character in quiet.characters:
                character._root_moved = False
            for character in quiet.told:
                character._invalidate_attachments()
            others = [k for k in loud if self.active[k]]
        for k in others:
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
