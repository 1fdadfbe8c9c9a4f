"""``LookAt``: the neck and head turned toward a target, within limits, eased in and out.

The look direction is the character's forward (+z of its model space) carried by the head's pose, so it works
for any rig. The direction to the target is clamped in yaw and pitch relative to the body's facing (a head does
not turn round), then the turn is shared between the neck and the head (``shares``), each turned in world space
and written back as local rotations. Added after the Animator (and after :class:`~engine.animation.foot_ik.FootIK`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from engine.animation.ik import orthonormal
from engine.animation.look_kernels import look_turn
from engine.scene.component import Component
from engine.scene.rows import RowComponent, RowField
from engine.scene.told import counted, told_property


class Nearby:
    """A :class:`LookAt` target: ``point()`` (world cm) while ``whom`` is within ``within`` cm of ``looker`` on the
    ground, else None. As data, the look system tells who is in range for all lookers at once."""

    def __init__(self, looker, whom, point: Callable[[], np.ndarray], within: float):
        self.looker, self.whom, self.point, self.within = looker, whom, point, float(within)

    def in_range(self) -> bool:
        return bool(np.linalg.norm((self.whom.world_position - self.looker.world_position)[[0, 2]]) < self.within)

    def __call__(self) -> np.ndarray | None:
        return self.point() if self.in_range() else None


TARGETS = [0]  # counts every target set on any LookAt (a system lists its lookers again)


class LookAt(RowComponent, Component):
    """Turns ``joints`` (names, neck first, head last) toward ``target()`` (world cm, or None: look ahead)."""

    weight = RowField()  # how far it is turned to its target now (0 to 1), kept in the look system's rows

    def __init__(self, target: Callable[[], np.ndarray | None], joints: tuple[str, ...] = ("Neck", "Head"),
                 shares: tuple[float, ...] = (0.4, 1.0), yaw_limit: float = 70.0, pitch_limit: float = 35.0,
                 ease: float = 0.25):
        self._own_rows()
        self.target, self.names, self.shares = target, joints, shares
        self.yaw_limit, self.pitch_limit, self.ease = yaw_limit, pitch_limit, ease
        self.weight = 0.0
        self.joints: list[int] | None = None
        self.looking = np.zeros(3)  # the head's look direction after this update (world)

    target = told_property("target", "What it looks at: a callable giving a world point (cm), or None (look ahead).",
                           counted(TARGETS))

    def _joints(self) -> list[int]:
        if self.joints is None:
            skeleton = self.owner.skeleton
            self.joints = [skeleton.index(n) for n in self.names if n in skeleton]
            bind = skeleton.bind_world[self.joints[-1], :3, :3] if self.joints else np.eye(3)
            self.forward_in_head = np.linalg.solve(orthonormal(bind), np.array([0.0, 0.0, 1.0]))
        return self.joints

    def update(self, dt: float) -> None:
        joints = self._joints()
        if not joints:
            return
        character = self.owner
        head = joints[-1]
        target = self.target()
        k = 1.0 if self.ease <= 0 else 1.0 - np.exp(-dt / self.ease)
        self.weight += ((1.0 if target is not None else 0.0) - self.weight) * k
        if self.weight < 1e-3:  # not looking: the Animator's pose as it is
            self.weight, self.looking = 0.0, np.zeros(3)
            return
        pose = character.computed_pose()
        joints_array = np.array(joints, np.int64)
        shares = np.array(self.shares[:len(joints)], float)
        aim = np.zeros(3) if target is None else np.asarray(target, float)
        rotations = np.empty((len(joints), 4))
        look_turn(pose.world, np.ascontiguousarray(character.world_matrix), pose.parents, joints_array, shares,
                  self.forward_in_head, aim, target is not None, float(self.weight), float(self.yaw_limit),
                  float(self.pitch_limit), rotations)
        pose.rotations[joints] = rotations
        pose.dirty = True
        pose = character.computed_pose()
        self.looking = orthonormal(pose.world[head, :3, :3]) @ self.forward_in_head
        character._invalidate_attachments()
