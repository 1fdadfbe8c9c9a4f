"""``FootIK``: each foot on the ground under it, with the general two-bone IK solver (:mod:`engine.animation.ik`).

As Unity's foot IK or Unreal's foot placement: after the Animator has posed the character for flat ground, each
ankle is moved up or down so that its height above the ground under it is the clip's height above the flat
floor (a planted foot stays planted on a ramp or a step). The hips are lowered as far as the lower foot needs,
so that it can reach; each leg's hip and knee are then turned by :func:`~engine.animation.ik.solve_two_bone`,
bone lengths kept, the knee bending where it bent. Where the ground under both feet is the floor under the
character, nothing is changed (the pose stays the Animator's, bit for bit).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from engine.animation.ik import solve_two_bone
from engine.scene.component import Component


class FootIK(Component):
    """``ground(x, z, feet)`` gives the height of the ground (world cm) at (x, z) for a character whose feet are at
    ``feet``; ``legs`` are (hip, knee, ankle) joint indices, one chain a leg. Added after the Animator."""

    def __init__(self, ground: Callable[[float, float, float], float], legs: list[tuple[int, int, int]],
                 tolerance: float = 0.01):
        self.ground, self.legs, self.tolerance = ground, [tuple(int(j) for j in leg) for leg in legs], tolerance
        self.hips_drop = 0.0          # cm the hips were lowered this frame
        self.ground_under: list[float] = [0.0] * len(self.legs)  # the ground's height under each ankle

    def update(self, dt: float) -> None:
        character = self.owner
        pose = character.computed_pose()
        floor = float(character.world_position[1])
        ankles = np.array([pose.world[a, :3, 3] for _, _, a in self.legs])
        self.ground_under = [float(self.ground(x, z, floor)) for x, _, z in ankles]
        targets = ankles[:, 1] - floor + np.array(self.ground_under)  # the clip's height above the floor, kept
        change = targets - ankles[:, 1]
        self.hips_drop = 0.0
        if not len(change) or np.all(np.abs(change) < self.tolerance):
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
        root_world = character.world_matrix
        facing = root_world[:3, :3] @ np.array([0.0, 0.0, 1.0])
        for (hip, knee, ankle), height in zip(self.legs, targets, strict=True):
            now = pose.world[ankle, :3, 3]
            if abs(now[1] - height) < self.tolerance:
                continue
            target = np.array([now[0], height, now[2]])
            pole = pose.world[knee, :3, 3] + facing * 50.0
            solve_two_bone(pose, (hip, knee, ankle), target, pole, root_world)
        character.computed_pose()
        character._invalidate_attachments()
