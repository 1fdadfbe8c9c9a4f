"""``System``: one job stepped for every component of one kind in a scene at once.

As Bevy's systems and queries or Unity's jobs over entities: a system names the component class it steps
(:attr:`System.kind`); each fixed step the :class:`~engine.scene.scene.Scene` hands it every enabled component of
that kind in the scene, in the scene graph's order, and the objects' own update skips them. ``batched`` False
steps each component on its own, in Python, in the same order: the reference the batch is tested against.
Components of other kinds (a user's own) still run per object, after the systems.
"""

from __future__ import annotations

from engine.scene.component import ENABLED, Component


class System:
    """Steps every enabled component of :attr:`kind` in a scene; subclasses give :meth:`step_batch` (all at once) and
    may give :meth:`step_each` (one by one, the reference; by default each component's own ``update``)."""

    kind: type = Component
    name = "system"

    def __init__(self):
        self.members: list = []

    def claims(self, component: Component) -> bool:
        """Whether this system steps ``component`` (by default: every instance of :attr:`kind`)."""
        return isinstance(component, self.kind)

    def adopt(self, members: list) -> None:
        """The components this system steps from now on (the scene's structure changed): kept in order."""
        self.members = members

    def enabled_members(self) -> list:
        """The members that are enabled, listed again only when one's ``enabled`` was set (ENABLED) or the members
        changed."""
        at, of, listed = self._enabled_list
        if at != ENABLED[0] or of is not self.members:
            listed = [c for c in self.members if c.enabled]
            self._enabled_list = (ENABLED[0], self.members, listed)
        return listed

    _enabled_list: tuple = (-1, None, [])  # (ENABLED when listed, of which members, the enabled ones)

    def step(self, dt: float, batched: bool = True) -> None:
        members = self.enabled_members()
        if not members:
            return
        if batched:
            self.step_batch(members, dt)
        else:
            self.step_each(members, dt)

    def step_each(self, members: list, dt: float) -> None:
        for component in members:
            component.update(dt)

    def step_batch(self, members: list, dt: float) -> None:
        self.step_each(members, dt)

    def before_draw(self, root, batched: bool = True) -> None:
        """Called by :meth:`Scene.draw <engine.scene.scene.Scene.draw>` before the objects draw (a system that
        skins everything at once does it here)."""
