"""Behaviours attached to a GameObject (entity-component), so objects gain features without subclassing."""

from __future__ import annotations

import sys
import time
from typing import TYPE_CHECKING

from engine.scene.told import counted, told_property

if TYPE_CHECKING:
    from engine.scene.game_object import GameObject

STRUCTURE = [0]
"""Bumped whenever a component or a child is added or removed anywhere: systems look at the scene again."""


def structure_changed() -> None:
    STRUCTURE[0] += 1


ENABLED = [0]  # counts every change of any component's ``enabled``


class Component:
    """A behaviour with its own ``update(dt)`` and ``draw()``; ``owner`` is the GameObject it is on. ``system``: the
    :class:`~engine.scene.system.System` that steps it with the others of its kind (None: its owner updates it)."""

    owner: GameObject | None = None
    system = None
    _on = True
    enabled = told_property("on", "Whether it updates (and draws); setting it is counted in ENABLED, so that a system "
                            "lists its enabled members again.", counted(ENABLED))

    def on_attach(self, owner: GameObject) -> None:
        """Called when the component is added to ``owner``."""

    def on_detach(self) -> None:
        """Called when the component is removed."""

    def update(self, dt: float) -> None:
        """Advance by ``dt`` seconds."""

    def draw(self) -> None:
        """Draw, if the component has anything to draw."""


PROFILE: list[dict[str, float] | None] = [None]
"""While a scene profiles its steps: milliseconds by component class, added up by :func:`run_update`."""


def run_update(component: Component, dt: float) -> None:
    """``component.update(dt)``; a user's component (not the engine's own) that raises is reported once, with its
    object's name, and taken off its object, so that the rest of the scene goes on."""
    profile = PROFILE[0]
    start = time.perf_counter() if profile is not None else 0.0
    try:
        component.update(dt)
    except Exception as exc:
        if type(component).__module__.startswith("engine."):
            raise
        owner = component.owner
        name = owner.name if owner is not None else "(no object)"
        print(f"warning: {name}: component {type(component).__name__} raised {type(exc).__name__}: {exc}; "
              "taken off the object", file=sys.stderr)
        if owner is not None:
            owner.remove_component(component)
    if profile is not None:
        name = type(component).__name__
        profile[name] = profile.get(name, 0.0) + (time.perf_counter() - start) * 1000
