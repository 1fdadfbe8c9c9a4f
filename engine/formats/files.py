"""Reading a file's bytes, with the project's error when it cannot be read."""

from __future__ import annotations

from os import PathLike
from pathlib import Path

from engine.errors import FormatError


def read_bytes(path: str | PathLike) -> bytes:
    try:
        return Path(path).read_bytes()
    except OSError as exc:
        raise FormatError(path, None, f"cannot read the file ({exc.strerror or exc})") from None
