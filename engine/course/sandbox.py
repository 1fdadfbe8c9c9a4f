"""A student's code, run for the grader in a child process: each call under its own CPU time and memory limit.

:class:`Sandbox` starts :mod:`engine.course.student_worker` on the student's copy, inside bubblewrap where it is
available (:mod:`engine.course.confinement`), and sends it one call at a time. The answer comes back on a pipe
this process opened, as arrays only (never pickles, never a verdict): the grader judges them against results it
computed itself.

The limits measure the student's code, not the machine: a call may use :class:`Limits`' CPU time (a multiple of
what the project's own solution used for the same call, measured in the same run), read from ``/proc`` while it
runs, and may sit blocked (sleeping, waiting) for :data:`BLOCKED_LIMIT` seconds; :data:`WALL_BACKSTOP` is the
clock's last word. A call stopped by the blocked or wall limit, or by the CPU limit while the machine is busier
than its cores, is run once more in a fresh worker before it is reported. One that allocates past
:data:`MEMORY_LIMIT` fails; one that ends the process is said so; after any of these the next call gets a fresh
worker.
"""

from __future__ import annotations

import io
import json
import os
import select
import signal
import struct
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from engine.course import confinement, process_tree, student_worker

CPU_MULTIPLE = 20.0        # a call may use this many times the reference solution's CPU time ...
CPU_FLOOR = 2.0            # ... and never less than this many seconds
CPU_UNMEASURED = 30.0      # seconds of CPU for a call the reference did not make
START_LIMIT = 60.0         # seconds of CPU for the worker's own start (the interpreter, numpy, numba)
BLOCKED_LIMIT = 10.0       # seconds a call may wait without computing (sleeping, blocked on input)
WALL_BACKSTOP = 600.0      # seconds of the clock, whatever the machine is doing
MEMORY_LIMIT = 1536 << 20  # bytes of address space of the worker (the sample character through the tree path
# needs about 550 MB)
MAX_ANSWER = 256 << 20     # bytes an answer may be
POLL = 0.05                # seconds between looks at the worker's CPU time
MEASURABLE = process_tree.measurable()

REFUSED = {"write": "wrote outside its folder: refused", "read": "read a file outside its folder: refused",
           "list": "listed a folder outside its own: refused", "process": "started a process: refused",
           "signal": "sent a signal to another process: refused", "network": "opened a network connection: refused",
           "native": "loaded or called C library functions directly: refused"}


class StudentFailure(Exception):
    """The student's call did not give an answer: the message says how, in words for the student."""


class _Stopped(Exception):
    """A limit stopped the call: ``kind`` is "cpu", "blocked" or "wall"."""

    def __init__(self, kind: str, message: str):
        super().__init__(message)
        self.kind = kind


@dataclass
class Limits:
    """Each call's CPU limit: ``multiple`` × the reference solution's CPU seconds for that call (by key), at
    least ``floor``."""

    reference: dict[str, float] = field(default_factory=dict)
    multiple: float = CPU_MULTIPLE
    floor: float = CPU_FLOOR

    def cpu(self, key: str) -> float:
        if key not in self.reference:
            return max(self.floor, CPU_UNMEASURED)
        return max(self.floor, self.multiple * self.reference[key])

    def said(self, key: str, limit: float) -> str:
        """The limit in words, for the report: what it is a multiple of, or that it is the floor."""
        if key not in self.reference:
            return f"took more than {limit:.1f} s of CPU time"
        if limit <= self.floor:
            return f"took more than {limit:.1f} s of CPU time (the least any call is allowed)"
        return f"took more than {self.multiple:g}× the reference solution's CPU time ({limit:.1f} s)"


def busy() -> bool:
    """Whether more work is waiting than this machine has cores (the last minute's load average)."""
    try:
        return os.getloadavg()[0] > (len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity")
                                     else os.cpu_count() or 1)
    except OSError:
        return False


class Sandbox:
    """The student's copy in ``folder``, its functions called in a worker process (confined when ``confine``).

    ``hidden``: folders the worker must not see (the class's other submissions, the reports). ``record``: keep
    the CPU seconds each call took, by key, in :attr:`used` (how the reference solution is timed).
    """

    def __init__(self, folder: Path, limits: Limits | None = None, memory_limit: int = MEMORY_LIMIT,
                 confine: bool | None = None, hidden: list[Path] | None = None, blocked_limit: float = BLOCKED_LIMIT,
                 wall_limit: float = WALL_BACKSTOP, record: bool = False):
        self.folder, self.memory_limit = Path(folder).resolve(), memory_limit
        self.limits = limits or Limits()
        self.confine = confinement.unavailable() is None if confine is None else confine
        self.hidden = [Path(h).resolve() for h in (hidden or [])]
        self.blocked_limit, self.wall_limit, self.record = blocked_limit, wall_limit, record
        self.process: subprocess.Popen | None = None
        self.results: int | None = None
        self.scratch: tempfile.TemporaryDirectory | None = None
        self.calls: dict[str, int] = {}  # calls of each name in this worker
        self.used: dict[str, float] = {}
        self.refused: list[str] = []

    def _command(self, write: int) -> tuple[list[str], str]:
        """The worker's command line, and its scratch folder as the worker sees it."""
        source = Path(student_worker.__file__).read_text()
        where = confinement.Confinement(self.folder, self.hidden)
        if self.confine:
            scratch = confinement.SCRATCH
        else:
            self.scratch = tempfile.TemporaryDirectory(prefix="grader_scratch_")
            scratch = os.path.realpath(self.scratch.name)
        settings = {"scratch": scratch, "hidden": [str(h) for h in where.hidden_folders()],
                    "secret": [str(h) for h in self.hidden],
                    "readable": [str(r) for r in where.readable()]}
        command = [sys.executable, "-I", "-c", source, str(write), str(self.folder), json.dumps(settings)]
        return (confinement.confined(command, where) if self.confine else command), scratch

    def _start(self) -> None:
        read, write = os.pipe()
        command, scratch = self._command(write)
        env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "NUMBA"))}
        env.update({"HOME": scratch, "TMPDIR": scratch, "NUMBA_CACHE_DIR": f"{scratch}/numba",
                    "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
                    "NUMBA_NUM_THREADS": "1", "PYTHONDONTWRITEBYTECODE": "1"})
        limit = self.memory_limit

        def limits() -> None:
            import resource
            _, hard = resource.getrlimit(resource.RLIMIT_AS)
            cap = limit if hard == resource.RLIM_INFINITY else min(limit, hard)
            resource.setrlimit(resource.RLIMIT_AS, (cap, cap))
            resource.setrlimit(resource.RLIMIT_CORE, (0, 0))

        self.process = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL,
                                        stderr=subprocess.DEVNULL, cwd=self.folder, env=env, pass_fds=(write,),
                                        preexec_fn=limits, start_new_session=True)
        os.close(write)
        self.results, self.calls = read, {}
        try:
            header, _ = self._answer("starting your code", START_LIMIT, "start")
        except _Stopped as exc:
            self.close()
            raise StudentFailure(f"the grader's worker did not start ({exc})") from None
        if header.get("status") != "ready":
            self.close()
            raise StudentFailure("the grader's worker did not start")

    def close(self) -> None:
        if self.process is not None:
            if self.process.poll() is None:
                try:
                    os.killpg(self.process.pid, signal.SIGKILL)  # the worker and all it started
                except OSError:
                    self.process.kill()
            self.process.wait()
            if self.process.stdin:
                try:
                    self.process.stdin.close()
                except OSError:
                    pass
        if self.results is not None:
            os.close(self.results)
        if self.scratch is not None:
            self.scratch.cleanup()
        self.process = self.results = self.scratch = None

    def __enter__(self) -> Sandbox:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def call(self, name: str, *args: np.ndarray, frame: tuple[int, int] | None = None, module: str | None = None,
             keywords: dict | None = None) -> tuple[str, dict]:
        """Call the student's ``name`` (a function of ``engine.skinning.equation``, or ``"character"`` with ``frame``
        (clip, frame)); returns (what it returned: ``"array"``, ``"None"``, ``"a str"``…, the answer's arrays) or
        raises :class:`StudentFailure`."""
        request = {"call": name, **({"frame": list(frame)} if frame is not None else {}),
                   **({"module": module} if module else {}), **({"keywords": keywords} if keywords else {})}
        payload = student_worker.message_bytes(request, {f"arg{k}": a for k, a in enumerate(args)})
        said = {"character": "drawing the character with your functions",
                "load character": "loading the sample character with your copy of the engine",
                "skeleton": "loading and posing the skeleton with your functions"}.get(name, name)
        if name == "character" and (self.process is None or not self.calls.get(name)):
            self.call("load character")  # the sample's loading timed apart from the first frame's skinning
        for attempt in (1, 2):
            try:
                header, arrays = self._send(name, said, payload)
                break
            except _Stopped as exc:
                self.close()  # the next call starts afresh
                if attempt == 2 or not (exc.kind != "cpu" or busy()):
                    raise StudentFailure(str(exc)) from None
        status = header.get("status")
        self.refused += [REFUSED[k] for k in header.get("refused", []) if k in REFUSED and REFUSED[k] not in self.refused]
        if status == "ok":
            return str(header.get("result", "array")), arrays
        message = str(header.get("message", ""))[:500]
        if status == "not implemented":
            raise StudentFailure(f"not implemented yet: {message}")
        if status == "out of memory":
            raise StudentFailure(f"{said} ran out of memory (the limit is {self.memory_limit >> 20} MB)")
        raise StudentFailure(f"raised {message}")

    def _send(self, name: str, said: str, payload: bytes) -> tuple[dict, dict]:
        if self.process is None:
            self._start()
        key = name + (":first" if self.calls.get(name, 0) == 0 else "")
        self.calls[name] = self.calls.get(name, 0) + 1
        try:
            self.process.stdin.write(payload)
            self.process.stdin.flush()
            return self._answer(said, self.limits.cpu(key), key)
        except StudentFailure:
            self.close()
            raise
        except (BrokenPipeError, OSError):
            self.close()
            raise StudentFailure(f"{said}: the student's code ended the grader's process before the call") from None

    def _answer(self, name: str, cpu_limit: float, key: str) -> tuple[dict, dict[str, np.ndarray]]:
        """Read one answer from the result pipe within the call's limits."""
        clock = _Clock(self.process.pid, name, cpu_limit, self.limits.said(key, cpu_limit), self.blocked_limit,
                       self.wall_limit)
        buffer = b""
        needed = 4
        stage = "head"
        header: dict = {}
        while True:
            while len(buffer) < needed:
                ready, _, _ = select.select([self.results], [], [], POLL)
                if not ready:
                    clock.check()
                    continue
                chunk = os.read(self.results, 1 << 20)
                if not chunk:
                    raise StudentFailure(f"{name} ended the grader's process instead of returning "
                                         f"({self._how_it_ended()})")
                buffer += chunk
            if stage == "head":
                needed = 4 + struct.unpack("<I", buffer[:4])[0] + 8
                stage = "header"
            elif stage == "header":
                size = struct.unpack("<I", buffer[:4])[0]
                try:
                    header = json.loads(buffer[4:4 + size])
                except ValueError:
                    raise StudentFailure(f"{name}: the answer was not readable (did the student's code write to the "
                                         "grader's pipe?)") from None
                payload = struct.unpack("<Q", buffer[4 + size:12 + size])[0]
                if payload > MAX_ANSWER:
                    raise StudentFailure(f"{name} returned more than {MAX_ANSWER >> 20} MB")
                start, needed, stage = 12 + size, 12 + size + payload, "payload"
            else:
                try:
                    with np.load(io.BytesIO(buffer[start:needed]), allow_pickle=False) as data:
                        arrays = {k: data[k] for k in data.files}
                    if self.record:
                        self.used[key] = max(self.used.get(key, 0.0), clock.used())
                    return header, arrays
                except (ValueError, OSError) as exc:
                    raise StudentFailure(f"{name}: the answer was not readable ({exc})") from None

    def _how_it_ended(self) -> str:
        try:
            code = self.process.wait(timeout=5)
        except subprocess.TimeoutExpired:
            return "its process closed the answer pipe"
        if self.confine and code > 128:  # bubblewrap passes a signal on as 128 + its number
            code = 128 - code
        return f"signal {-code}" if code < 0 else f"exit code {code}"


class _Clock:
    """One call's limits, checked while its answer is awaited: CPU time, time blocked, and the wall backstop."""

    def __init__(self, pid: int, name: str, cpu_limit: float, cpu_said: str, blocked_limit: float, wall_limit: float):
        self.pid, self.name, self.cpu_limit, self.cpu_said = pid, name, cpu_limit, cpu_said
        self.blocked_limit, self.wall_limit = blocked_limit, wall_limit
        self.start = self.last = time.monotonic()
        self.cpu0 = self.cpu = process_tree.tree_usage(pid).cpu
        self.blocked = 0.0

    def used(self) -> float:
        return process_tree.tree_usage(self.pid).cpu - self.cpu0

    def check(self) -> None:
        now = time.monotonic()
        if not MEASURABLE:  # no /proc: the clock stands in for the CPU, with room for a busy machine
            if now - self.start > 3 * self.cpu_limit:
                raise _Stopped("wall", f"{self.name} did not return within {3 * self.cpu_limit:.1f} s")
            return
        usage = process_tree.tree_usage(self.pid)
        if usage.cpu - self.cpu0 > self.cpu_limit:
            raise _Stopped("cpu", f"{self.name} {self.cpu_said}")
        if usage.cpu <= self.cpu and not usage.runnable:
            self.blocked += now - self.last
        self.last, self.cpu = now, usage.cpu
        if self.blocked > self.blocked_limit:
            raise _Stopped("blocked", f"{self.name} waited without computing for more than {self.blocked_limit:g} s "
                                      "(wall time while blocked: sleeping, or waiting for something that never came)")
        if now - self.start > self.wall_limit:
            raise _Stopped("wall", f"{self.name} did not return within {self.wall_limit:g} s of wall time")
