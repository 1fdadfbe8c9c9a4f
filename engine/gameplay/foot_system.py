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

from engine.animation import foot_ik
from engine.animation.foot_ik import LEVEL, FootIK, normals_around, slope_points
from engine.gameplay.collision import CollisionWorld
from engine.scene.component import STRUCTURE
from engine.scene.game_object import world_matrices
from engine.scene.system import System


class LevelFeet:
    """A rig's feet as the system found them this step: the ground under each ankle (N,L) and whether each stood
    level (its pose the Animator's, nothing placed). A level foot's ``ground_under``, ``hips_drop`` and ``tilt``
    are read from here (no pass over a thousand feet to write them)."""

    def __init__(self, owners: list, legs: int):
        self.ground = np.zeros((len(owners), legs))
        self.level = np.zeros(len(owners), bool)
        self.poses = [owner.pose for owner in owners]
        self._rows: tuple = (-1, None, None)

    def batch_rows(self) -> tuple:
        """The batch all these feet's poses are rows of, and their rows there (None, None: they are not); asked again
        when the scene's structure changes (the batches are made again only then)."""
        if self._rows[0] != STRUCTURE[0]:
            batch = self.poses[0].batch if self.poses else None
            if batch is None or any(pose.batch is not batch for pose in self.poses):
                self._rows = (STRUCTURE[0], None, None)
            else:
                self._rows = (STRUCTURE[0], batch, np.array([pose.batch_row for pose in self.poses], np.int64))
        return self._rows[1:]


class FootSystem(System):
    kind = FootIK
    name = "foot IK"

    def __init__(self, world: CollisionWorld):
        super().__init__()
        self.world = world
        self._rigs: list[tuple[list[int], list[int], np.ndarray]] = []
        self._asked = -1

    def claims(self, component) -> bool:
        ground = getattr(component, "ground", None)
        return type(component) is FootIK and getattr(ground, "__self__", None) is self.world and \
            getattr(ground, "__func__", None) is CollisionWorld.ground_height

    def adopt(self, members: list) -> None:
        for foot in self.members:  # (what the system held for each, theirs again)
            foot._own()
            foot._shared = None
        super().adopt(members)
        self._rigs, self._asked = self._by_legs(members), self._key(members)

    @staticmethod
    def _key(members: list) -> int:
        """What the grouping depends on: every foot's legs and tolerance, as counted by their setters."""
        return foot_ik.SETTINGS[0]

    @staticmethod
    def _by_legs(members: list) -> list[tuple]:
        """The members of each rig's legs, looked at together: (their rows, the ankles, their tolerances, their
        LevelFeet, the feet and their owners)."""
        by_legs: dict[tuple, list[int]] = {}
        for m, foot in enumerate(members):
            foot._own()
            by_legs.setdefault(tuple(a for _, _, a in foot.legs), []).append(m)
        rigs = []
        for ankles, rows in by_legs.items():
            feet = [members[m] for m in rows]
            level = LevelFeet([foot.owner for foot in feet], len(ankles))
            for k, foot in enumerate(feet):
                foot._shared = (level, k)
            rigs.append((rows, list(ankles), np.array([foot.tolerance for foot in feet]), level, feet,
                         [foot.owner for foot in feet]))
        return rigs

    def step_batch(self, members: list, dt: float) -> None:
        if len(members) != len(self.members):  # (some are disabled: grouped for this step, and again after)
            rigs, self._asked = self._by_legs(members), -1
        else:  # (as the scene's structure last grouped them, unless a leg or a tolerance was set since)
            key = self._key(members)
            if key != self._asked:
                self._rigs, self._asked = self._by_legs(members), key
            rigs = self._rigs
        for rig in rigs:
            self._step_rig(*rig)

    def _step_rig(self, rows: list[int], legs: list[int], tolerance: np.ndarray, level: LevelFeet, feet: list,
                  owners: list) -> None:
        poses = level.poses
        for owner, pose in zip(owners, poses, strict=True):  # (each pose brought up to date: most are)
            if pose.dirty or owner._root_moved:
                owner.computed_pose()
        batch, at = level.batch_rows()
        if batch is not None:  # (the animation's rows: one index)
            ankles = batch.world[at[:, None], np.array(legs, np.int64)[None, :], :3, 3]  # (N, L, 3)
        else:  # (every joint's matrix copied at once, then the ankles picked: 4x quicker than each one's ankles)
            ankles = np.array([pose.world for pose in poses])[:, legs][:, :, :3, 3]
        floors = world_matrices(owners)[:, 1, 3]  # (cached: read, not composed)
        floor = np.repeat(floors, len(legs))
        flat = ankles.reshape(-1, 3)
        ground = self.world.ground_heights(flat[:, 0], flat[:, 2], floor).reshape(len(feet), len(legs))
        change = (ankles[:, :, 1] - floors[:, None] + ground) - ankles[:, :, 1]
        normals = self._normals(flat, floor).reshape(len(feet), len(legs), 3)
        moving = (np.abs(change) >= tolerance[:, None]).any(axis=1) if len(legs) else np.zeros(len(feet), bool)
        moving |= (1.0 - normals[:, :, 1] > LEVEL).any(axis=1)
        level.ground[:], level.level[:] = ground, ~moving  # (the level ones as their own update leaves them: the
        for k in np.flatnonzero(moving).tolist():       # Animator's pose, the ground noted, read from here)
            feet[k].place(ankles[k], ground[k], normals[k], float(floors[k]))  # (what its own update does)

    def _normals(self, points: np.ndarray, floor: np.ndarray) -> np.ndarray:
        """(N,3) the ground's normal under each point, as :meth:`FootIK.update` finds it (an edge is no slope)."""
        return normals_around(self.world.ground_heights(*slope_points(points[:, 0], points[:, 2]), np.tile(floor, 4)))
