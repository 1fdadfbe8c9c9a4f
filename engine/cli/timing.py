"""Best-of-N wall-clock timing for the benchmarks."""

from __future__ import annotations

import time
from collections.abc import Callable


def best_time(fn: Callable[[], object], repeat: int, warmup: bool = True) -> float:
    """The fastest of ``repeat`` runs of ``fn``, in seconds (after one untimed run when ``warmup``)."""
    if warmup:
        fn()
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best
