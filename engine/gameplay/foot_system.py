"""``FootSystem``: every :class:`~engine.animation.foot_ik.FootIK` standing on a collision world's ground, at once.

Each step it asks the ground under every ankle of every character in one compiled call
(:meth:`CollisionWorld.ground_heights <engine.gameplay.collision.CollisionWorld.ground_heights>`). A character
whose feet are where the ground is (the floor under it, or a step it stands level on) keeps the Animator's pose, as
its own update would leave it; only the others (on a ramp, by a step) go through the two-bone solve of their own
update. The poses themselves are still computed one character at a time.
"""

from __future__ import annotations

import numpy as np

from engine.animation.foot_ik import FootIK
from engine.gameplay.collision import CollisionWorld
from engine.scene.system import System


class FootSystem(System):
    kind = FootIK
    name = "foot IK"

    def __init__(self, world: CollisionWorld):
        super().__init__()
        self.world = world

    def claims(self, component) -> bool:
        ground = getattr(component, "ground", None)
        return type(component) is FootIK and getattr(ground, "__self__", None) is self.world and \
            getattr(ground, "__func__", None) is CollisionWorld.ground_height

    def step_batch(self, members: list, dt: float) -> None:
        ankles, floors, rows = [], [], []
        for m, foot in enumerate(members):
            character = foot.owner
            pose = character.computed_pose()
            legs = [a for _, _, a in foot.legs]
            ankles.append(pose.world[legs, :3, 3])
            floors.append(np.full(len(legs), float(character.world_position[1])))
            rows.append(np.full(len(legs), m))
        if not ankles:
            return
        ankles, floors, rows = np.concatenate(ankles), np.concatenate(floors), np.concatenate(rows)
        ground = self.world.ground_heights(ankles[:, 0], ankles[:, 2], floors)
        change = (ankles[:, 1] - floors + ground) - ankles[:, 1]
        tolerance = np.array([members[m].tolerance for m in rows])
        moving = np.zeros(len(members), bool)
        np.logical_or.at(moving, rows, np.abs(change) >= tolerance)
        start = 0
        for m, foot in enumerate(members):
            count = len(foot.legs)
            if moving[m]:
                foot.update(dt)
            else:
                foot.ground_under = [float(g) for g in ground[start:start + count]]
                foot.hips_drop = 0.0
            start += count
