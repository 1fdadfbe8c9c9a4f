"""Reading a file's bytes with the project's error, and writing files atomically (temporary name, then rename)."""

from __future__ import annotations

import os
import tempfile
from os import PathLike
from pathlib import Path

from engine.errors import FormatError

_UMASK = os.umask(0)
os.umask(_UMASK)


def read_bytes(path: str | PathLike) -> bytes:
    try:
        return Path(path).read_bytes()
    except OSError as exc:
        raise FormatError(path, None, f"cannot read the file ({exc.strerror or exc})") from None


def atomic_write_bytes(path: str | PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` whole or not at all: a temporary file in the same folder, renamed when complete."""
    path = Path(path)
    if path.is_dir():
        raise FormatError(path, None, "cannot write the file: it is a folder")
    if not path.parent.is_dir():
        raise FormatError(path, None, f"cannot write the file: the folder {path.parent} does not exist")
    fd, temp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    try:
        os.chmod(temp, 0o666 & ~_UMASK)  # as an ordinary new file would be, not mkstemp's 0600
        with os.fdopen(fd, "wb") as out:
            out.write(data)
        os.replace(temp, path)
    except OSError as exc:
        Path(temp).unlink(missing_ok=True)
        raise FormatError(path, None, f"cannot write the file ({exc.strerror or exc})") from None
    except BaseException:
        Path(temp).unlink(missing_ok=True)
        raise


def atomic_write_text(path: str | PathLike, text: str) -> None:
    atomic_write_bytes(path, text.encode("utf-8"))
