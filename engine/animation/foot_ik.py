"""``FootIK``: each foot on the ground under it, with the general two-bone IK solver (:mod:`engine.animation.ik`).

As Unity's foot IK or Unreal's foot placement: after the Animator has posed the character for flat ground, each
ankle is moved up or down so that its height above the ground under it is the clip's height above the flat
floor (a planted foot stays planted on a ramp or a step). The hips are lowered as far as the lower foot needs,
so that it can reach; each leg's hip and knee are then turned by :func:`~engine.animation.ik.solve_two_bone`,
bone lengths kept, the knee bending where it bent. A planted foot on a slope is then turned to it: the ankle turns
the foot by the rotation that takes straight up to the ground's normal (limited to ``max_tilt``, the ankle's range),
fully while the ankle is at its standing height and less as it lifts, gone ``PLANTED_FADE`` cm above. Where the
ground under both feet is the floor under the character, level, nothing is changed (the pose stays the Animator's,
bit for bit).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from engine.animation.foot_kernels import ground_turn, two_bone_chain
from engine.scene.component import Component
from engine.scene.told import counted, told_property

PLANTED_FADE = 8.0  # cm above its standing height over which a lifting foot leaves the ground's slope for the clip's
SLOPE_STEP = 3.0  # cm either side of the ankle where the ground's slope is measured
LEVEL = 1e-4  # a ground normal's tilt (1 - its up component) below which the ground is level


def ground_normals(ahead: np.ndarray, behind: np.ndarray) -> np.ndarray:
    """(..., 3) unit ground normals from the heights ``SLOPE_STEP`` cm ahead of and behind each point along x and z
    ((..., 2) each); straight up where an edge (a step) is that near: steeper than 45° is no slope."""
    h = (ahead - behind) / (2 * SLOPE_STEP)
    n = np.stack([-h[..., 0], np.ones(h.shape[:-1]), -h[..., 1]], axis=-1)
    n[np.abs(h).max(axis=-1) > 1.0] = (0.0, 1.0, 0.0)
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


def slope_points(x: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The (4N,) points ``SLOPE_STEP`` cm either side of each of N points, where :func:`normals_around` wants their
    ground: ahead along x, ahead along z, behind along x, behind along z, each a block of N."""
    d = SLOPE_STEP
    return np.concatenate([x + d, x, x - d, x]), np.concatenate([z, z + d, z, z - d])


def normals_around(heights: np.ndarray) -> np.ndarray:
    """(N,3) the ground normals (:func:`ground_normals`) from the ground's heights at :func:`slope_points` (4N,)."""
    around = np.asarray(heights, float).reshape(2, 2, -1).transpose(0, 2, 1)
    return ground_normals(around[0], around[1])


SETTINGS = [0]  # counts every change of any FootIK's legs or tolerance (a system groups its feet again)


class FootIK(Component):
    """``ground(x, z, feet)`` gives the height of the ground (world cm) at (x, z) for a character whose feet are at
    ``feet``; ``legs`` are (hip, knee, ankle) joint indices, one chain a leg. Added after the Animator."""

    def __init__(self, ground: Callable[[float, float, float], float], legs: list[tuple[int, int, int]],
                 tolerance: float = 0.01, max_tilt: float = 30.0):
        self.ground, self.legs, self.tolerance = ground, legs, tolerance
        self.max_tilt = max_tilt      # degrees: the most a foot is turned to the ground (the ankle's range)
        self._shared: tuple | None = None  # (the foot system's LevelFeet, this foot's row) while it steps this foot
        self._hips_drop = 0.0
        self._ground_under: list[float] = [0.0] * len(self.legs)
        self._tilt: list[float] = [0.0] * len(self.legs)

    # what a frame did: a foot the foot system found level (its pose the Animator's) keeps them in the system's arrays
    def _level(self) -> int:
        """This foot's row in the foot system's arrays if the system found it level this step, else -1."""
        shared = self._shared
        return shared[1] if shared is not None and shared[0].level[shared[1]] else -1

    def _own(self) -> None:
        """What the foot system holds for this foot, into its own fields (before one of them is set)."""
        k = self._level()
        if k >= 0:
            level = self._shared[0]
            self._ground_under, self._hips_drop, self._tilt = level.ground[k].tolist(), 0.0, [0.0] * len(self._legs)
            level.level[k] = False

    @property
    def hips_drop(self) -> float:
        """cm the hips were lowered this frame."""
        return 0.0 if self._level() >= 0 else self._hips_drop

    @hips_drop.setter
    def hips_drop(self, value: float) -> None:
        self._own()
        self._hips_drop = value

    @property
    def ground_under(self) -> list[float]:
        """The ground's height under each ankle."""
        k = self._level()
        return self._shared[0].ground[k].tolist() if k >= 0 else self._ground_under

    @ground_under.setter
    def ground_under(self, value: list[float]) -> None:
        self._own()
        self._ground_under = value

    @property
    def tilt(self) -> list[float]:
        """Degrees each foot was turned to the ground this frame (set anew, not changed in place)."""
        return [0.0] * len(self._legs) if self._level() >= 0 else self._tilt

    @tilt.setter
    def tilt(self, value: list[float]) -> None:
        self._own()
        self._tilt = value

    legs = told_property("legs", "(hip, knee, ankle) joint indices, one chain a leg (set anew, not changed in place).",
                         counted(SETTINGS), lambda legs: tuple(tuple(int(j) for j in leg) for leg in legs))
    tolerance = told_property("tolerance", "cm an ankle may be off its target before its leg is solved.",
                              counted(SETTINGS), float)

    def ground_normal(self, x: float, z: float, feet: float) -> np.ndarray:
        """The ground's unit normal at (x, z), from its heights ``SLOPE_STEP`` cm either side (:func:`ground_normals`)."""
        xs, zs = slope_points(np.array([x], float), np.array([z], float))
        return normals_around([self.ground(a, b, feet) for a, b in zip(xs, zs, strict=True)])[0]

    def update(self, dt: float) -> None:
        character = self.owner
        pose = character.computed_pose()
        floor = float(character.world_position[1])
        ankles = np.array([pose.world[a, :3, 3] for _, _, a in self.legs]).reshape(-1, 3)
        x, z = ankles[:, 0], ankles[:, 2]  # under each ankle, then either side of it (its slope)
        xs, zs = slope_points(x, z)
        heights = self.ground_heights(np.concatenate([x, xs]), np.concatenate([z, zs]), floor)
        self.place(ankles, heights[:len(x)], normals_around(heights[len(x):]), floor)

    def ground_heights(self, x: np.ndarray, z: np.ndarray, floor: float) -> np.ndarray:
        """The ground's heights at points (x, z) for feet at ``floor``: in one call where the ground is a collision
        world's (its compiled ``ground_heights``), else one ``ground`` call each."""
        world = getattr(self.ground, "__self__", None)
        many = getattr(world, "ground_heights", None)
        if many is not None and getattr(self.ground, "__name__", "") == "ground_height":
            return np.asarray(many(x, z, np.full(len(x), floor)), float)
        return np.array([float(self.ground(a, b, floor)) for a, b in zip(x.tolist(), z.tolist(), strict=True)])

    def place(self, ankles: np.ndarray, ground_under: np.ndarray, normals: np.ndarray, floor: float) -> None:
        """The feet of the pose the Animator left, whose ``ankles`` (L,3) stand over ground at ``ground_under`` (L,)
        sloped as ``normals`` (L,3), the character's feet at ``floor``: placed on it (what :meth:`update` does once
        it has asked the ground; the foot system asks for every character at once)."""
        character = self.owner
        pose = character.pose
        self.ground_under = [float(g) for g in ground_under]
        targets = ankles[:, 1] - floor + ground_under  # the clip's height above the floor, kept
        change = targets - ankles[:, 1]
        self.hips_drop, self.tilt = 0.0, [0.0] * len(self.legs)
        sloped = bool((1.0 - normals[:, 1] > LEVEL).any()) if len(normals) else False
        if not len(change) or (np.all(np.abs(change) < self.tolerance) and not sloped):
            return
        drop = min(0.0, float(change.min()))
        if drop < 0.0:
            self.hips_drop = -drop
            root_world = character.world_matrix
            for joint in np.flatnonzero(pose.parents < 0):  # the skeleton's roots, moved down in world space
                local = np.linalg.solve(root_world[:3, :3], np.array([0.0, drop, 0.0]))
                pose.translations[joint] += local
            pose.dirty = True
        pose = character.computed_pose()
        root_world = np.ascontiguousarray(character.world_matrix)
        facing = root_world[:3, 2]  # (the model's +z in the world)
        solved = np.empty((3, 4))
        for (hip, knee, ankle), height in zip(self.legs, targets.tolist(), strict=True):
            now = pose.world[ankle, :3, 3]
            if abs(now[1] - height) < self.tolerance:
                continue
            target = np.array([now[0], height, now[2]])
            pole = pose.world[knee, :3, 3] + facing * 50.0
            two_bone_chain(pose.world, pose.parents, hip, knee, ankle, target, pole, root_world, solved)
            pose.rotations[[hip, knee, ankle]] = solved
            pose.dirty = True
        if sloped:
            self._turn_to_the_ground(character, ankles[:, 1] - floor, normals)
        character.computed_pose()
        character._invalidate_attachments()

    def _turn_to_the_ground(self, character, heights: np.ndarray, normals: np.ndarray) -> None:
        """Turn each planted foot (its ankle ``heights`` above the floor in the clip) to its ground's normal."""
        pose = character.computed_pose()
        root = np.ascontiguousarray(character.world_matrix)
        bind = character.skeleton.bind_world
        for k, ((_, _, ankle), height, normal) in enumerate(zip(self.legs, heights.tolist(), normals, strict=True)):
            standing = float(root[1, :3] @ bind[ankle, :3, 3])  # its height above the root, standing
            planted = min(max(1.0 - (height - standing) / PLANTED_FADE, 0.0), 1.0)
            angle = min(math.degrees(math.acos(min(max(float(normal[1]), -1.0), 1.0))), self.max_tilt) * planted
            if angle < 1e-3:
                continue
            ground_turn(pose.world, pose.parents, root, ankle, np.ascontiguousarray(normal, float), angle,
                        pose.rotations[ankle])
            pose.dirty = True
            self._tilt[k] = angle  # (place has made them its own)
