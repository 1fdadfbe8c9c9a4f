"""The benchmarks as instruments: a search that finds what fits, and a timing that sees a slower kernel."""

from __future__ import annotations

from engine.cli.crowd_search import largest_within


def test_the_crowd_search_returns_the_limit_when_everything_fits_and_the_edge_when_not():
    assert largest_within(lambda n: 1.0, limit=40_000) == (40_000, 1.0)
    calls = []

    def linear(n: int) -> float:
        calls.append(n)
        return n * 0.01  # 16.67 ms at 1,667

    n, ms = largest_within(linear, limit=40_000)
    assert 1_610 <= n <= 1_667 and ms <= 1000 / 60 and linear(n + 60) > 1000 / 60
    assert largest_within(lambda n: 100.0) == (0, 0.0)  # not even the first size fits
    off_by_one = largest_within(lambda n: 16.0 if n <= 1_000 else 17.0, limit=40_000)
    assert 970 <= off_by_one[0] <= 1_000
