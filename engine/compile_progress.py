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
    out = stream or sys.stderr
    if _installed or not wanted(out):
        return
    from numba.core import event

    state = {"depth": 0, "header": False, "start": 0.0, "ticker": None, "stop": None}

    def tick(stop: threading.Event) -> None:
        while not stop.wait(1.0):
            print(".", end="", file=out, flush=True)

    class Listener(event.Listener):
        def on_start(self, ev) -> None:
            state["depth"] += 1
            if state["depth"] > 1:
                return
            if not state["header"]:
                print("compiling the engine's kernels (numba, once per install; later runs load them):", file=out,
                      flush=True)
                state["header"] = True
            dispatcher = (ev.data or {}).get("dispatcher")
            name = getattr(getattr(dispatcher, "py_func", None), "__name__", "a kernel")
            print(f"  {name} ...", end="", file=out, flush=True)
            state["start"] = time.perf_counter()
            stop = threading.Event()
            state["stop"], state["ticker"] = stop, threading.Thread(target=tick, args=(stop,), daemon=True)
            state["ticker"].start()

        def on_end(self, ev) -> None:
            state["depth"] -= 1
            if state["depth"] > 0:
                return
            state["stop"].set()
            state["ticker"].join()
            print(f" {time.perf_counter() - state['start']:.1f} s", file=out, flush=True)

    event.register("numba:compile", Listener())
    _installed = True
