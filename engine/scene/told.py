"""Fields whose setting is told: a system that keeps a copy of what it read from its members reads again only when
one of these was set (a counter moved, or the object said it changed)."""

from __future__ import annotations

from collections.abc import Callable
from operator import attrgetter
from typing import Any


def counted(counter: list[int]) -> Callable[[Any], None]:
    """A teller that counts in ``counter`` (a one-item list a system compares with the count it read at)."""

    def tell(_obj) -> None:
        counter[0] += 1

    return tell


def told_property(name: str, doc: str, tell: Callable[[Any], None],
                  convert: Callable[[Any], Any] | None = None) -> property:
    """A field kept in ``_<name>``: setting it stores the value (turned by ``convert`` first), then calls
    ``tell(obj)``."""
    own = "_" + name

    if convert is None:
        def set_(self, value) -> None:
            setattr(self, own, value)
            tell(self)
    else:
        def set_(self, value) -> None:
            setattr(self, own, convert(value))
            tell(self)

    return property(attrgetter(own), set_, doc=doc)
