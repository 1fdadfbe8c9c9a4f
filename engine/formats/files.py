"""Reading a file's bytes with the project's error, and writing files atomically (temporary name, then rename)."""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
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


UTF8_BOM = b"\xef\xbb\xbf"


def without_bom(data: bytes) -> bytes:
    """Text files saved by some editors start with a UTF-8 byte-order mark: it is not part of the first line."""
    return data[len(UTF8_BOM):] if data.startswith(UTF8_BOM) else data


def atomic_write_bytes(path: str | PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` whole or not at all: a temporary file in the same folder, renamed when complete."""
    atomic_write_files({path: data})


def atomic_write_files(files: dict) -> None:
    """Write several files (path → bytes) whole or not at all: every one to a temporary name beside it first (a full
    disk or a refused folder then leaves nothing behind), then all renamed into place."""
    temps: list[tuple[str, Path]] = []
    try:
        for path, data in files.items():
            path = Path(path)
            if path.is_dir():
                raise FormatError(path, None, "cannot write the file: it is a folder")
            if not path.parent.is_dir():
                raise FormatError(path, None, f"cannot write the file: the folder {path.parent} does not exist")
            try:
                fd, temp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
            except OSError as exc:  # the folder refuses new files: say so of the user's path, not of a temporary name
                raise FormatError(path, None, f"cannot write the file ({exc.strerror or exc})") from None
            temps.append((temp, path))
            try:
                os.chmod(temp, 0o666 & ~_UMASK)  # as an ordinary new file would be, not mkstemp's 0600
                with os.fdopen(fd, "wb") as out:
                    out.write(data)
            except OSError as exc:
                raise FormatError(path, None, f"cannot write the file ({exc.strerror or exc})") from None
        for temp, path in temps:
            try:
                os.replace(temp, path)
            except OSError as exc:
                raise FormatError(path, None, f"cannot write the file ({exc.strerror or exc})") from None
    finally:
        for temp, _ in temps:
            Path(temp).unlink(missing_ok=True)


def atomic_write_text(path: str | PathLike, text: str) -> None:
    atomic_write_bytes(path, text.encode("utf-8"))


def check_writable(path: str | PathLike) -> None:
    """Refuse now, before any work, an output path that cannot be written: a folder, a missing or read-only folder,
    a file the user may not replace (a real probe: a temporary file made and removed beside it)."""
    path = Path(path)
    if path.is_dir():
        raise FormatError(path, None, "cannot write the file: it is a folder")
    if not path.parent.is_dir():
        raise FormatError(path, None, f"cannot write the file: the folder {path.parent} does not exist")
    if path.exists() and not os.access(path, os.W_OK):
        raise FormatError(path, None, "cannot write the file (Permission denied)")
    try:
        fd, probe = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".probe", dir=path.parent)
    except OSError as exc:
        raise FormatError(path, None, f"cannot write the file ({exc.strerror or exc})") from None
    os.close(fd)
    os.unlink(probe)


class StagedFolder:
    """Where :func:`staged_folder` has files written: ``stage / name`` is a path in the staging folder."""

    def __init__(self, path: Path):
        self.path = path
        self.asked: list[str] = []
        self.written: list[Path] = []

    def __truediv__(self, name: str) -> Path:
        self.asked.append(name)
        return self.path / name


@contextmanager
def staged_folder(target: str | PathLike) -> Iterator[StagedFolder]:
    """Write several files into ``target`` all together or not at all.

    They are written into a hidden staging folder beside ``target`` and moved in when the block ends
    without an error; on an error ``target`` is left as it was (not even created).
    """
    target = Path(target)
    if target.exists() and not target.is_dir():
        raise FormatError(target, None, "expected a folder to write into; this is a file")
    # the stage on the target's own file system (inside it when it exists, e.g. a mount point), so that the files
    # move in by renaming
    anchor = target if target.is_dir() else next(p for p in [target.parent, *target.parent.parents] if p.is_dir())
    try:
        stage = StagedFolder(Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".part", dir=anchor)))
    except OSError as exc:
        raise FormatError(target, None, f"cannot write into this folder ({exc.strerror or exc})") from None
    try:
        try:
            yield stage
        except FormatError as exc:  # a file of the stage: named where the user will look for it, under the target
            inside = Path(exc.path)
            if stage.path == inside or stage.path in inside.parents:
                raise FormatError(target / inside.relative_to(stage.path), exc.where, exc.expected) from None
            raise
        order = {name: i for i, name in reversed(list(enumerate(stage.asked)))}
        staged_files = sorted(stage.path.iterdir(), key=lambda p: (order.get(p.name, len(order)), p.name))
        for staged in staged_files:  # every place checked before anything moves
            if (target / staged.name).is_dir():
                raise FormatError(target / staged.name, None, "cannot write the file: it is a folder")
        try:
            target.mkdir(parents=True, exist_ok=True)
            for staged in staged_files:
                os.replace(staged, target / staged.name)
                stage.written.append(target / staged.name)
        except OSError as exc:
            raise FormatError(target, None, f"cannot write into this folder ({exc.strerror or exc})") from None
    finally:
        shutil.rmtree(stage.path, ignore_errors=True)
