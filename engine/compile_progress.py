"""A word while numba compiles: no silent wait on a first run.

The engine's kernels are compiled by numba once per install and loaded from its cache afterwards. When one is
compiled (numba's ``numba:compile`` event, which a cache load does not raise), :func:`announce_compiles` says
which, and a dot every second while it takes, on standard error:

    compiling the engine's kernels (numba, once per install; later runs load them):
      sample_clip ... 2.3 s
"""

from __future__ import annotations

import sys
import threading
import time

_installed = False


def announce_compiles(stream=None) -> None:
    """Say on ``stream`` (standard error) what numba compiles and for how long, from now on in this process: on a
    terminal, or wherever ``SKINNING_COMPILE_NOTICE=1`` asks (a pipe read by a program keeps its lines as they
    were)."""
    from engine.progress import wanted
    global _installed
    if _installed or not wanted(stream or sys.stderr):
        return
    from numba.core import event

    header = {"said": False}
    local = threading.local()  # each thread's own compile (the warm-up thread compiles beside the main one)

    def say(text: str, end: str = "\n") -> None:  # a notice never breaks a compile: a closed stream says nothing
        try:
            print(text, end=end, file=stream or sys.stderr, flush=True)
        except (OSError, ValueError):
            pass

    def tick(stop: threading.Event) -> None:
        while not stop.wait(1.0):
            say(".", end="")

    class Listener(event.Listener):
        def on_start(self, ev) -> None:
            local.depth = getattr(local, "depth", 0) + 1
            if local.depth > 1:
                return
            local.start, local.stop = time.perf_counter(), threading.Event()
            local.ticker = threading.Thread(target=tick, args=(local.stop,), daemon=True)
            if not header["said"]:
                say("compiling the engine's kernels (numba, once per install; later runs load them):")
                header["said"] = True
            dispatcher = (ev.data or {}).get("dispatcher")
            say(f"  {getattr(getattr(dispatcher, 'py_func', None), '__name__', 'a kernel')} ...", end="")
            local.ticker.start()

        def on_end(self, ev) -> None:
            depth = getattr(local, "depth", 0)
            if depth <= 0:  # a compile that began before the listener was installed: nothing was said of it
                return
            local.depth = depth - 1
            if local.depth > 0:
                return
            local.stop.set()
            local.ticker.join()
            say(f" {time.perf_counter() - local.start:.1f} s")

    event.register("numba:compile", Listener())
    _installed = True
