"""``Scene``: owns the root ``GameObject``; updates it at a fixed timestep and draws once per displayed frame.

``advance(elapsed)`` runs as many fixed steps (default 60 Hz) as the elapsed time holds, at most
``max_steps`` (a long stall is dropped, not caught up), and returns how many ran; a window calls it from
pyglet's clock, a headless run with ``1 / fps`` per frame. ``step_listeners`` run after every step.

A step runs the root's own components (the input), then each :class:`~engine.scene.system.System` in
:attr:`Scene.systems` over every component of its kind, then every object's other components, parents first.
``batched`` False steps the systems' components one by one (the reference). With :attr:`Scene.profile` a dict,
each step adds its milliseconds by system and, for the rest, by component class (a component's time includes
what it makes compute, as a pose).
"""

from __future__ import annotations

import time
from collections.abc import Callable

from engine.scene import component as components
from engine.scene.game_object import GameObject
from engine.scene.system import System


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
        self.systems: list[System] = []
        self.batched = True
        self.profile: dict[str, float] | None = None
        self._structure = -1

    def add(self, obj: GameObject) -> GameObject:
        return self.root.add_child(obj)

    def add_system(self, system: System) -> System:
        """Step ``system`` after the systems added before it, before every object's own components."""
        self.systems.append(system)
        self._structure = -1
        return system

    def _claim(self) -> None:
        """Hand each system the components of its kind (the scene changed since the last step)."""
        claimed: dict[int, list] = {id(s): [] for s in self.systems}
        seen = set()
        for node in self.root.traverse():
            if node is self.root:
                continue
            for component in node.components:
                system = next((s for s in self.systems if s.claims(component)), None)
                if system is not None:
                    claimed[id(system)].append(component)
                    seen.add(id(component))
                    component.system = system
        for system in self.systems:
            for component in system.members:
                if id(component) not in seen:
                    component.system = None  # left the scene: its owner updates it again
            system.adopt(claimed[id(system)])
        self._updated = [child for child in self.root.children if _has_own_updates(child)]
        self._structure = components.STRUCTURE[0]

    def update(self, dt: float) -> None:
        """One step: the root's components, the systems, then every object's own components and children."""
        if not self.systems:
            self.root.update(dt)
            return
        if self._structure != components.STRUCTURE[0]:
            self._claim()
        profile, root = self.profile, self.root
        for component in list(root.components):
            if component.enabled:
                components.run_update(component, dt)
        for system in self.systems:
            start = time.perf_counter() if profile is not None else 0.0
            system.step(dt, self.batched)
            if profile is not None:
                profile[system.name] = profile.get(system.name, 0.0) + (time.perf_counter() - start) * 1000
        components.PROFILE[0] = profile
        try:
            for child in self._updated:  # (an object whose components the systems all step has nothing left)
                child.update(dt)
        finally:
            components.PROFILE[0] = None

    def advance(self, elapsed: float) -> int:
        self._pending += elapsed
        ran = 0
        while self._pending >= self.step - 1e-9 and ran < self.max_steps:
            self._pending -= self.step
            self.update(self.step)
            self.time += self.step
            self.steps += 1
            ran += 1
            for listener in self.step_listeners:
                listener(self)
        if ran == self.max_steps:
            self._pending = min(self._pending, self.step)  # drop what a stall left over
        return ran

    def draw(self) -> None:
        """Each system's work before the draw (the skinning of all at once), then the objects' own draw."""
        for system in self.systems:
            system.before_draw(self.root, self.batched)
        self.root.draw()


def _has_own_updates(node: GameObject) -> bool:
    """Whether updating ``node`` would do anything once the systems have stepped their components: a component no
    system steps, or an object whose update does more than run components (a subclass's own), anywhere under it."""
    for obj in node.traverse():
        if not getattr(type(obj).update, "runs_components_only", False):
            return True
        if any(c.system is None for c in obj.components):
            return True
    return False
