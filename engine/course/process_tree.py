"""The CPU time a process and everything it started have used, read from ``/proc`` (Linux).

The grader limits a student's call by the CPU time its worker spends, not by the clock: on a busy machine a
correct call takes longer to finish but no more CPU. :func:`tree_usage` sums user and system time over the
worker, its descendants, and the children they have already reaped, and says whether any of them is running
or waiting for a core (a call that sleeps or blocks is neither).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

TICK = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100


@dataclass
class Usage:
    cpu: float       # seconds of CPU, user and system, of the whole tree
    runnable: bool   # some thread of the tree is running or waiting for a core


def _children(pid: int) -> list[int]:
    out: list[int] = []
    try:
        for task in Path(f"/proc/{pid}/task").iterdir():
            text = (task / "children").read_text()
            out += [int(c) for c in text.split()]
    except OSError:
        pass
    return out


def _own(pid: int) -> tuple[float, bool]:
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return 0.0, False
    utime, stime, cutime, cstime = (int(f) for f in fields[11:15])
    runnable = fields[0] == "R"
    if not runnable:
        try:
            runnable = any(Path(t, "stat").read_text().rsplit(")", 1)[1].split()[0] == "R"
                           for t in Path(f"/proc/{pid}/task").iterdir())
        except (OSError, IndexError):
            pass
    return (utime + stime + cutime + cstime) / TICK, runnable


def tree_usage(pid: int) -> Usage:
    """CPU time and state of ``pid`` and all its descendants (zero for a process that is gone)."""
    total, runnable, seen, todo = 0.0, False, set(), [pid]
    while todo:
        p = todo.pop()
        if p in seen:
            continue
        seen.add(p)
        cpu, running = _own(p)
        total, runnable = total + cpu, runnable or running
        todo += _children(p)
    return Usage(total, runnable)


def measurable() -> bool:
    """Whether this system shows process CPU times and children as :func:`tree_usage` reads them."""
    return Path(f"/proc/{os.getpid()}/task/{os.getpid()}/children").exists()
