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
    _nearby: tuple = ([], [])
    _targets: list = []

    def claims(self, component) -> bool:
        return type(component) is LookAt

    def adopt(self, members: list) -> None:
        super().adopt(members)
        self._nearby, self._targets = self._lookers(members), [c.target for c in members]

    @staticmethod
    def _lookers(members: list) -> tuple[list[int], list[Nearby]]:
        """The members whose target is :class:`Nearby`: their rows and targets."""
        nearby = [m for m, c in enumerate(members) if isinstance(c.target, Nearby)]
        return nearby, [members[m].target for m in nearby]

    def step_batch(self, members: list, dt: float) -> None:
        if len(members) != len(self.members):  # (some are disabled: listed for this step)
            looking = self._lookers(members)
        else:  # (as the scene's structure last listed them, unless a target was set since)
            targets = [c.target for c in members]
            if targets != self._targets:
                self._nearby, self._targets = self._lookers(members), targets
            looking = self._nearby
        nearby, targets = looking
        busy = np.ones(len(members), bool)
        if nearby:
            here = world_positions([t.looker for t in targets])
            there = world_positions([t.whom for t in targets])  # (the player for all: asked once)
            within = np.array([t.within for t in targets])
            gaps = np.linalg.norm((there - here)[:, [0, 2]], axis=1)
            resting = np.array([members[m].weight == 0.0 for m in nearby], bool)
            busy[nearby] = (gaps < within) | ~resting
        for m in np.flatnonzero(busy).tolist():
            members[m].update(dt)
