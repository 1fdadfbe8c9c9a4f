"""The project's exceptions: every bad input is reported with the file, the place and what was expected."""

from __future__ import annotations

from os import PathLike


class EngineError(Exception):
    """Base class of every error the engine raises on purpose."""


class FormatError(EngineError):
    """A file that does not follow its format: names the file, the line or element, and the expectation."""

    def __init__(self, path: str | PathLike | None, where: str | None, expected: str):
        self.path = str(path) if path is not None else "<data>"
        self.where = where
        self.expected = expected
        place = f"{self.path}:{where}" if where else self.path
        super().__init__(f"{place}: {expected}")


class MismatchError(EngineError):
    """Files that are each valid but do not fit together (mesh, weights and skeleton)."""


def listed(names: list[str], limit: int = 8) -> str:
    """The first ``limit`` names, with "…" (and how many more) when there are more: for one-line messages."""
    more = len(names) - limit
    return ", ".join(names[:limit]) + (f", … ({more} more)" if more > 0 else "")
