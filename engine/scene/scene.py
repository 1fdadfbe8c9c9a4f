"""``Scene``: owns the root ``GameObject``; updates it at a fixed timestep and draws once per displayed frame.

``advance(elapsed)`` runs as many fixed steps (default 60 Hz) as the elapsed time holds, at most
``max_steps`` (a long stall is dropped, not caught up), and returns how many ran; a window calls it from
pyglet's clock, a headless run with ``1 / fps`` per frame. ``step_listeners`` run after every step.
"""

from __future__ import annotations

from collections.abc import Callable

from engine.scene.game_object import GameObject


class Scene:
    """A root :class:`GameObject` updated at a fixed step: :meth:`advance` by a frame's time runs whole steps (at most
    ``max_steps``, a stall is dropped), then one :meth:`draw`."""

    def __init__(self, name: str = "scene", step: float = 1 / 60, max_steps: int = 5):
        self.root = GameObject(name)
        self.step, self.max_steps = step, max_steps
        self.time = 0.0
        self.steps = 0
        self._pending = 0.0
        self.step_listeners: list[Callable[[Scene], None]] = []

    def add(self, obj: GameObject) -> GameObject:
        return self.root.add_child(obj)

    def advance(self, elapsed: float) -> int:
        self._pending += elapsed
        ran = 0
        while self._pending >= self.step - 1e-9 and ran < self.max_steps:
            self._pending -= self.step
            self.root.update(self.step)
            self.time += self.step
            self.steps += 1
            ran += 1
            for listener in self.step_listeners:
                listener(self)
        if ran == self.max_steps:
            self._pending = min(self._pending, self.step)  # drop what a stall left over
        return ran

    def draw(self) -> None:
        self.root.draw()
