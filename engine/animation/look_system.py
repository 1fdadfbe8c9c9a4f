"""``LookSystem``: every :class:`~engine.animation.look_at.LookAt` of a scene, stepped at once.

Most lookers, most of the time, have nothing to look at and are not looking: for a :class:`~engine.animation.look_at
.Nearby` target, who is in range is found for all of them in one numpy step, and a looker out of range whose
weight is already 0 is left as it is (its own update would leave it so). The others (in range, easing out, or with a
target of their own) turn their heads through their own update, in the scene's order.
"""

from __future__ import annotations

import numpy as np

from engine.animation.look_at import LookAt, Nearby
from engine.scene.game_object import world_positions
from engine.scene.system import System


class LookSystem(System):
    kind = LookAt
    name = "look at"

    def claims(self, component) -> bool:
        return type(component) is LookAt

    def step_batch(self, members: list, dt: float) -> None:
        nearby = [m for m, c in enumerate(members) if isinstance(c.target, Nearby)]
        busy = np.ones(len(members), bool)
        if nearby:
            targets = [members[m].target for m in nearby]
            lookers = np.array([t.looker.world_position for t in targets])
            whom = world_positions([t.whom for t in targets])  # (the player for all: asked once)
            within = np.array([t.within for t in targets])
            gaps = np.linalg.norm((whom - lookers)[:, [0, 2]], axis=1)
            resting = np.array([members[m].weight == 0.0 for m in nearby], bool)
            busy[nearby] = (gaps < within) | ~resting
        for m in np.flatnonzero(busy):
            members[m].update(dt)
