"""``LookSystem``: every :class:`~engine.animation.look_at.LookAt` of a scene, stepped at once.

Most lookers, most of the time, have nothing to look at and are not looking: for a :class:`~engine.animation.look_at
.Nearby` target, who is in range is found for all of them in one numpy step, and a looker out of range whose
weight is already 0 is left as it is (its own update would leave it so). The others (in range, easing out, or with a
target of their own) turn their heads through their own update, in the scene's order.
"""

from __future__ import annotations

import numpy as np

from engine.animation.look_at import TARGETS, LookAt, Nearby
from engine.scene.game_object import PlacedRows
from engine.scene.rows import Rows, row_spec, rows_for
from engine.scene.system import System


class LookSystem(System):
    kind = LookAt
    name = "look at"
    _listed: tuple | None = None  # (TARGETS when listed, rows with a Nearby target, their lookers, whoms, ranges)

    def __init__(self):
        super().__init__()
        self.rows = Rows(row_spec(LookAt))

    def claims(self, component) -> bool:
        return type(component) is LookAt

    def adopt(self, members: list) -> None:
        self.rows = rows_for(members, self.members, row_spec(LookAt))
        super().adopt(members)
        self._listed = None

    @staticmethod
    def _lookers(members: list) -> tuple:
        """(TARGETS now, the members whose target is :class:`Nearby`, their lookers, whom they look at (each
        distinct one once) and ranges)."""
        nearby = [m for m, c in enumerate(members) if isinstance(c.target, Nearby)]
        targets = [members[m].target for m in nearby]
        return (TARGETS[0], np.array(nearby, np.int64), PlacedRows([t.looker for t in targets]),
                PlacedRows([t.whom for t in targets]), np.array([t.within for t in targets]))

    def step_batch(self, members: list, dt: float) -> None:
        if len(members) != len(self.members):  # (some are disabled: listed for this step, weights read from each)
            listed, weights = self._lookers(members), np.array([c.weight for c in members])
        else:  # (as the scene's structure last listed them, unless a target was set since; weights: the rows')
            if self._listed is None or self._listed[0] != TARGETS[0]:
                self._listed = self._lookers(members)
            listed, weights = self._listed, self.rows.weight
        _, nearby, lookers, whoms, within = listed
        busy = np.ones(len(members), bool)
        if len(nearby):
            gaps = np.linalg.norm((whoms.world_positions() - lookers.world_positions())[:, [0, 2]], axis=1)
            busy[nearby] = (gaps < within) | (weights[nearby] != 0.0)
        for m in np.flatnonzero(busy).tolist():
            members[m].update(dt)
