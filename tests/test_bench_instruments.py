"""The benchmarks as instruments: a search that finds what fits, and a timing that sees a slower kernel."""

from __future__ import annotations

import pytest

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


def weights_rows(capsys) -> dict[int, float]:
    from engine.cli.bench_weights import run_weights
    run_weights(levels=1)
    rows = {}
    for line in capsys.readouterr().out.splitlines():
        cells = [c.strip() for c in line.split("|")]
        if len(cells) == 3 and cells[0].replace(",", "").isdigit():
            rows[int(cells[0].replace(",", ""))] = float(cells[2])
    return rows


def test_the_weights_benchmark_prints_its_rows_and_sees_a_slower_solver(capsys, monkeypatch):
    import time

    import engine.skinning.auto_weights as auto_weights
    rows = weights_rows(capsys)
    assert set(rows) == {4_930, 19_690} and all(seconds > 0 for seconds in rows.values())
    solve = auto_weights.compute_weights

    def slowed(*args, **kw):
        time.sleep(0.3)
        return solve(*args, **kw)
    monkeypatch.setattr(auto_weights, "compute_weights", slowed)
    slow = weights_rows(capsys)
    assert all(slow[n] >= rows[n] + 0.25 for n in rows), (rows, slow)


@pytest.mark.slow
def test_each_deliberate_fault_is_caught_by_the_tests_that_guard_it(tmp_path):
    """Five faults (tests/mutations.py), each applied to a copy of the project: its guarding tests must fail."""
    from tests.mutations import MUTATIONS, caught
    for k, mutation in enumerate(MUTATIONS):
        failed, tail = caught(mutation, tmp_path / str(k))
        assert failed, f"{mutation.name}: the tests passed with the fault in\n{tail}"
