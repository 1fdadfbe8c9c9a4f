"""Where a student's worker runs: inside bubblewrap, seeing nothing it may not see and changing nothing.

:func:`confined` wraps the worker's command in ``bwrap``: the whole filesystem read-only; the instructor's home,
``/tmp`` and the folders :class:`Confinement` names (the class's submissions, the reports, the other students'
copies) replaced by empty folders; the student's own copy mounted read-only; a private scratch folder (``/tmp``,
size-limited) the only place it can write; no network, no view of other processes, a user with no
capabilities, a session of its own, and death with the grader. The Python the grader runs (and its packages)
stays readable, since the worker is run by it.

Where bubblewrap is missing or cannot make namespaces (macOS, a locked-down container), :func:`unavailable`
says so in one line and how to fix it.
"""

from __future__ import annotations

import functools
import os
import shutil
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

SCRATCH = "/tmp"            # the worker's only writable folder, private to it
SCRATCH_SIZE = 256 << 20    # bytes the scratch folder may hold
INSTALL = ("bubblewrap isolates each student's code; install it (Debian/Ubuntu: sudo apt-get install bubblewrap; "
           "Fedora: sudo dnf install bubblewrap)")


@dataclass
class Confinement:
    """What one worker may see: its copy (read-only) and the grader's Python; ``hidden`` folders are emptied."""

    copy: Path
    hidden: list[Path] = field(default_factory=list)

    def readable(self) -> list[Path]:
        """The folders the worker needs: the interpreter's prefixes and its import path (which holds the grader's own
        project when it is installed editable: read-only, and behind the student's copy on the path)."""
        here = Path(__file__).resolve().parents[2]
        wanted = {Path(sys.prefix), Path(sys.base_prefix), Path(sys.exec_prefix), here}
        wanted |= {Path(p) for p in sys.path if p and Path(p).is_dir()}
        wanted.add(Path(os.path.realpath(sys.executable)).parent)
        resolved = sorted({Path(os.path.realpath(p)) for p in wanted if Path(p).exists()})
        return [p for p in resolved if p != Path("/")]

    def hidden_folders(self) -> list[Path]:
        """Every folder emptied for the worker: home, the temporary folders, and the grader's own."""
        home = Path(os.path.expanduser("~"))
        broad = [home, Path("/tmp"), Path("/var/tmp"), Path("/dev/shm"), Path("/run/user")]
        import tempfile
        broad.append(Path(tempfile.gettempdir()))
        return sorted({Path(os.path.realpath(p)) for p in broad + list(self.hidden) if Path(p).is_dir()})


def _bwrap() -> str | None:
    return shutil.which("bwrap")


@functools.lru_cache(maxsize=1)
def unavailable() -> str | None:
    """Why workers cannot be confined here (one line, with how to fix it), or None when they can."""
    if not sys.platform.startswith("linux"):
        return f"student code cannot be isolated on {sys.platform} (bubblewrap needs Linux)"
    bwrap = _bwrap()
    if bwrap is None:
        return f"bubblewrap (bwrap) is not installed: {INSTALL}"
    probe = [bwrap, "--ro-bind", "/", "/", "--unshare-all", "--unshare-user", "--die-with-parent", "true"]
    try:
        run = subprocess.run(probe, capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"bubblewrap cannot run here ({exc}): {INSTALL}"
    if run.returncode != 0:
        why = (run.stderr.strip().splitlines() or ["no reason given"])[-1]
        return f"bubblewrap cannot make a sandbox here ({why}); user namespaces may be disabled in this container"
    return None


def confined(command: list[str], where: Confinement, keep_fds: tuple[int, ...] = ()) -> list[str]:
    """``command`` run inside bubblewrap as :class:`Confinement` says (call only when :func:`unavailable` is None)."""
    args = [_bwrap() or "bwrap", "--ro-bind", "/", "/", "--dev", "/dev", "--proc", "/proc"]
    hidden = where.hidden_folders()
    readable = where.readable()
    broad = [h for h in hidden if h not in where.hidden]
    scratch = Path(SCRATCH)
    if scratch not in broad:
        broad.append(scratch)
    for folder in broad:  # the scratch folder is one of them, size-limited; all before what is bound back
        args += (["--size", str(SCRATCH_SIZE)] if folder == scratch else []) + ["--tmpfs", str(folder)]
    for folder in readable:  # the interpreter may live under home (pyenv, a venv): bound back read-only
        if any(_inside(folder, h) for h in broad):
            args += ["--ro-bind", str(folder), str(folder)]
    for folder in hidden:
        if folder not in broad:
            args += ["--tmpfs", str(folder)]
    for folder in readable:  # ... and back again if a named folder held it
        if any(_inside(folder, Path(os.path.realpath(h))) for h in where.hidden):
            args += ["--ro-bind", str(folder), str(folder)]
    copy = Path(os.path.realpath(where.copy))
    args += ["--ro-bind", str(copy), str(copy), "--chdir", str(copy)]
    args += ["--unshare-all", "--unshare-user", "--uid", "65534", "--gid", "65534", "--disable-userns",
             "--cap-drop", "ALL", "--new-session", "--die-with-parent", "--hostname", "sandbox"]
    return args + ["--"] + command


def _inside(path: Path, folder: Path) -> bool:
    return path == folder or folder in path.parents
