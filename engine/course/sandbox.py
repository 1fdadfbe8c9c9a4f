"""A student's code, run for the grader in a child process: each call under its own time and memory limit.

:class:`Sandbox` starts :mod:`engine.course.student_worker` with the student's copy on the path and sends it
one call at a time. The answer comes back on a pipe this process opened, as arrays only (never pickles, never
a verdict): the grader judges them against results it computed itself. A call that does not answer within
:data:`TIME_LIMIT` is stopped; one that allocates past :data:`MEMORY_LIMIT` fails; one that ends the process
is said so; after any of these the next call gets a fresh worker.
"""

from __future__ import annotations

import io
import json
import os
import select
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from engine.course import student_worker

TIME_LIMIT = 10.0          # seconds a call may take
MEMORY_LIMIT = 1536 << 20  # bytes of address space of the worker (the sample character through the tree path
# needs about 550 MB)
MAX_ANSWER = 256 << 20     # bytes an answer may be


class StudentFailure(Exception):
    """The student's call did not give an answer: the message says how, in words for the student."""


class Sandbox:
    """The student's copy in ``folder``, its functions called in a worker process."""

    def __init__(self, folder: Path, time_limit: float = TIME_LIMIT, memory_limit: int = MEMORY_LIMIT):
        self.folder, self.time_limit, self.memory_limit = Path(folder).resolve(), time_limit, memory_limit
        self.process: subprocess.Popen | None = None
        self.results: int | None = None

    def _start(self) -> None:
        read, write = os.pipe()
        env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
        env["PYTHONPATH"] = str(self.folder)  # the student's engine, not this one
        limit = self.memory_limit

        def limits() -> None:
            import resource
            _, hard = resource.getrlimit(resource.RLIMIT_AS)
            cap = limit if hard == resource.RLIM_INFINITY else min(limit, hard)
            resource.setrlimit(resource.RLIMIT_AS, (cap, cap))
            resource.setrlimit(resource.RLIMIT_CORE, (0, 0))

        self.process = subprocess.Popen([sys.executable, student_worker.__file__, str(write)], stdin=subprocess.PIPE,
                                        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=self.folder,
                                        env=env, pass_fds=(write,), preexec_fn=limits)
        os.close(write)
        self.results = read

    def close(self) -> None:
        if self.process is not None:
            if self.process.poll() is None:
                self.process.kill()
            self.process.wait()
            if self.process.stdin:
                self.process.stdin.close()
        if self.results is not None:
            os.close(self.results)
        self.process = self.results = None

    def __enter__(self) -> Sandbox:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def call(self, name: str, *args: np.ndarray, frame: tuple[int, int] | None = None, module: str | None = None,
             keywords: dict | None = None) -> tuple[str, dict]:
        """Call the student's ``name`` (a function of ``engine.skinning.equation``, or ``"character"`` with ``frame``
        (clip, frame)); returns (what it returned: ``"array"``, ``"None"``, ``"a str"``…, the answer's arrays) or
        raises :class:`StudentFailure`."""
        if self.process is None:
            self._start()
        request = {"call": name, **({"frame": list(frame)} if frame is not None else {}),
                   **({"module": module} if module else {}), **({"keywords": keywords} if keywords else {})}
        name = {"character": "drawing the character with your functions",
                "skeleton": "loading and posing the skeleton with your functions"}.get(name, name)
        try:
            self.process.stdin.write(student_worker.message_bytes(request, {f"arg{k}": a for k, a in enumerate(args)}))
            self.process.stdin.flush()
            header, arrays = self._answer(name)
        except StudentFailure:
            self.close()  # the next call starts afresh
            raise
        except (BrokenPipeError, OSError):
            self.close()
            raise StudentFailure(f"{name}: the student's code ended the grader's process before the call") from None
        status = header.get("status")
        if status == "ok":
            return str(header.get("result", "array")), arrays
        message = str(header.get("message", ""))[:500]
        if status == "not implemented":
            raise StudentFailure(f"not implemented yet: {message}")
        if status == "out of memory":
            raise StudentFailure(f"{name} ran out of memory (the limit is {self.memory_limit >> 20} MB)")
        raise StudentFailure(f"raised {message}")

    def _answer(self, name: str) -> tuple[dict, dict[str, np.ndarray]]:
        """Read one answer from the result pipe within the time limit."""
        deadline = time.monotonic() + self.time_limit
        buffer = b""
        needed = 4
        stage = "head"
        header: dict = {}
        while True:
            while len(buffer) < needed:
                left = deadline - time.monotonic()
                ready, _, _ = select.select([self.results], [], [], max(left, 0.0))
                if not ready:
                    raise StudentFailure(f"{name} did not return within {self.time_limit:g} s")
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
                        return header, {k: data[k] for k in data.files}
                except (ValueError, OSError) as exc:
                    raise StudentFailure(f"{name}: the answer was not readable ({exc})") from None

    def _how_it_ended(self) -> str:
        try:
            code = self.process.wait(timeout=5)
        except subprocess.TimeoutExpired:
            return "its process closed the answer pipe"
        return f"signal {-code}" if code < 0 else f"exit code {code}"
