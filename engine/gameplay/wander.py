"""``WanderingController``: an NPC that idles, wanders between points near its home, and now and then waves."""

from __future__ import annotations

import numpy as np

from engine.gameplay.controller import CharacterController
from engine.gameplay.input import InputState


class WanderingController(CharacterController):
    """A controller whose move stick is a little brain: idle a while, walk to a point, sometimes wave."""

    def __init__(self, home: np.ndarray, rng: np.random.Generator, walk_speed: float, run_speed: float,
                 radius: float = 250.0):
        super().__init__(InputState(), lambda: 0.0, walk_speed, run_speed, turn_rate=240.0)
        self.home, self.rng, self.radius = np.asarray(home, float), rng, radius
        self.goal: np.ndarray | None = None
        self.wait = float(rng.uniform(0.5, 3.0))
        self.waves = 0

    def desired_velocity(self) -> np.ndarray:
        if self.goal is None:
            return np.zeros(3)
        offset = (self.goal - self.owner.position) * [1, 0, 1]
        distance = float(np.linalg.norm(offset))
        if distance < 20.0:
            return np.zeros(3)
        return offset / distance * self.walk_speed * min(1.0, distance / 60.0 + 0.3)

    def update(self, dt: float) -> None:
        if self.goal is not None and np.linalg.norm((self.goal - self.owner.position) * [1, 0, 1]) < 20.0:
            self.goal, self.wait = None, float(self.rng.uniform(1.0, 4.0))
            if self.rng.random() < 0.5 and self.animator is not None:
                self.animator.trigger("upper", "wave")
                self.waves += 1
        elif self.goal is None:
            self.wait -= dt
            if self.wait <= 0:
                angle, r = self.rng.uniform(0, 2 * np.pi), self.radius * np.sqrt(self.rng.uniform(0.1, 1.0))
                self.goal = self.home + np.array([np.cos(angle) * r, 0.0, np.sin(angle) * r])
        super().update(dt)
