"""``FootSystem``: every :class:`~engine.animation.foot_ik.FootIK` standing on a collision world's ground, at once.

Each step it asks the ground under every ankle of every character in one compiled call
(:meth:`CollisionWorld.ground_heights <engine.gameplay.collision.CollisionWorld.ground_heights>`). A character
whose feet are where the ground is (the floor under it, or a step it stands level on) and level keeps the Animator's
pose, as its own update would leave it; the others (on a ramp, by a step) are placed as their own update places them
(:meth:`FootIK.place <engine.animation.foot_ik.FootIK.place>`: the compiled two-bone solve and turn to the slope), on
the ground already asked for.
"""

from __future__ import annotations

import numpy as np

from engine.animation.foot_ik import LEVEL, FootIK, normals_around, slope_points
from engine.gameplay.collision import CollisionWorld
from engine.scene.game_object import world_matrices
from engine.scene.system import System


class FootSystem(System):
    kind = FootIK
    name = "foot IK"

    def __init__(self, world: CollisionWorld):
        super().__init__()
        self.world = world
        self._rigs: list[tuple[list[int], list[int], np.ndarray]] = []
        self._asked: list = []

    def claims(self, component) -> bool:
        ground = getattr(component, "ground", None)
        return type(component) is FootIK and getattr(ground, "__self__", None) is self.world and \
            getattr(ground, "__func__", None) is CollisionWorld.ground_height

    def adopt(self, members: list) -> None:
        super().adopt(members)
        self._rigs, self._asked = self._by_legs(members), self._key(members)

    @staticmethod
    def _key(members: list) -> list:
        return [(foot.legs, foot.tolerance) for foot in members]

    @staticmethod
    def _by_legs(members: list) -> list[tuple[list[int], list[int], np.ndarray]]:
        """The members of each rig's legs, looked at together: (their rows, the ankles, their tolerances)."""
        by_legs: dict[tuple, list[int]] = {}
        for m, foot in enumerate(members):
            by_legs.setdefault(tuple(a for _, _, a in foot.legs), []).append(m)
        return [(rows, list(ankles), np.array([members[m].tolerance for m in rows]))
                for ankles, rows in by_legs.items()]

    def step_batch(self, members: list, dt: float) -> None:
        if len(members) != len(self.members):  # (some are disabled: grouped for this step)
            rigs = self._by_legs(members)
        else:  # (as the scene's structure last grouped them, unless a leg or a tolerance was set since)
            key = self._key(members)
            if key != self._asked:
                self._rigs, self._asked = self._by_legs(members), key
            rigs = self._rigs
        for rows, legs, tolerance in rigs:
            self._step_rig(members, rows, legs, tolerance, dt)

    def _step_rig(self, members: list, rows: list[int], legs: list[int], tolerance: np.ndarray, dt: float) -> None:
        feet = [members[m] for m in rows]
        poses = [foot.owner.computed_pose() for foot in feet]
        batch = poses[0].batch
        if batch is not None and all(pose.batch is batch for pose in poses):  # (the animation's rows: one index)
            at = np.array([pose.batch_row for pose in poses], np.int64)
            ankles = batch.world[at[:, None], np.array(legs, np.int64)[None, :], :3, 3]  # (N, L, 3)
        else:  # (every joint's matrix copied at once, then the ankles picked: 4x quicker than each one's ankles)
            ankles = np.array([pose.world for pose in poses])[:, legs][:, :, :3, 3]
        floors = world_matrices([foot.owner for foot in feet])[:, 1, 3]  # (cached: read, not composed)
        floor = np.repeat(floors, len(legs))
        flat = ankles.reshape(-1, 3)
        ground = self.world.ground_heights(flat[:, 0], flat[:, 2], floor).reshape(len(feet), len(legs))
        change = (ankles[:, :, 1] - floors[:, None] + ground) - ankles[:, :, 1]
        normals = self._normals(flat, floor).reshape(len(feet), len(legs), 3)
        moving = (np.abs(change) >= tolerance[:, None]).any(axis=1) if len(legs) else np.zeros(len(feet), bool)
        moving |= (1.0 - normals[:, :, 1] > LEVEL).any(axis=1)
        for k, foot in enumerate(feet):
            if moving[k]:  # (what its own update does, with the ground this step asked for all at once)
                foot.place(ankles[k], ground[k], normals[k], float(floors[k]))
            else:  # as its own update leaves it: the Animator's pose, the ground noted
                foot.ground_under = ground[k].tolist()
                foot.hips_drop, foot.tilt = 0.0, [0.0] * len(legs)

    def _normals(self, points: np.ndarray, floor: np.ndarray) -> np.ndarray:
        """(N,3) the ground's normal under each point, as :meth:`FootIK.update` finds it (an edge is no slope)."""
        return normals_around(self.world.ground_heights(*slope_points(points[:, 0], points[:, 2]), np.tile(floor, 4)))
