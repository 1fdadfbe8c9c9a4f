"""The search every crowd benchmark shares (ours and the peers', which run it in their own processes): the largest
N whose frame fits in 16.7 ms, by doubling from ``start`` and then bisecting the gap to within about 3%."""

from __future__ import annotations

from collections.abc import Callable

BUDGET_MS = 1000.0 / 60.0


def largest_within(frame_ms: Callable[[int], float], start: int = 4, limit: int = 40_000,
                   budget: float = BUDGET_MS) -> tuple[int, float]:
    """The largest N with ``frame_ms(N) <= budget`` (0 if even ``start`` does not fit), and its ms."""
    low, low_ms, high, n = 0, 0.0, None, start
    while n <= limit:
        ms = frame_ms(n)
        if ms > budget:
            high = n
            break
        low, low_ms, n = n, ms, n * 2
    if high is None:  # every doubling fitted: the limit itself, if it fits too, is the answer
        ms = frame_ms(limit)
        if ms <= budget:
            return limit, ms
        high = limit
    while high - low > max(1, low // 32):
        mid = (low + high) // 2
        ms = frame_ms(mid)
        if ms <= budget:
            low, low_ms = mid, ms
        else:
            high = mid
    return low, low_ms
