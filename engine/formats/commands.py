"""Command scripts, a command a line: ``;`` or new lines between commands, ``#`` to the end of a line a comment.
The game's input scripts and the editor's edit scripts are both read with :func:`command_lines`."""

from __future__ import annotations

from collections.abc import Iterator


def command_lines(text: str, source: str) -> Iterator[tuple[list[str], str]]:
    """Each command's words and where it is (``"SOURCE: command N 'the command'"``, for its error line)."""
    for number, raw in enumerate(text.replace(";", "\n").splitlines(), 1):
        words = raw.split("#", 1)[0].split()
        if words:
            yield words, f"{source}: command {number} {' '.join(words)!r}"
