"""Behaviours attached to a GameObject (entity-component), so objects gain features without subclassing."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from engine.scene.game_object import GameObject


class Component:
    """A behaviour with its own ``update(dt)`` and ``draw()``; ``owner`` is the GameObject it is on."""

    owner: GameObject | None = None
    enabled: bool = True

    def on_attach(self, owner: GameObject) -> None:
        """Called when the component is added to ``owner``."""

    def on_detach(self) -> None:
        """Called when the component is removed."""

    def update(self, dt: float) -> None:
        """Advance by ``dt`` seconds."""

    def draw(self) -> None:
        """Draw, if the component has anything to draw."""
