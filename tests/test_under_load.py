"""The tests that depend on time, run three times in a row with both cores kept busy: a loaded machine must give the
results an idle one gives (the window tests wait on the app, the grader limits CPU time, the benchmarks' instruments
compare within one run)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from tests.conftest import ROOT, busy_loops

TIMED = (
    "tests/test_window.py",
    "tests/test_first_run.py",
    "tests/test_grader_hostile.py::test_a_function_that_loops_forever_is_stopped_at_its_limit_and_named",
    "tests/test_grader_isolation.py::test_a_call_that_sleeps_is_stopped_by_the_blocked_limit_and_said_so",
    "tests/test_bench_instruments.py::test_a_scene_frame_sees_a_slower_system",
    "tests/test_bench_instruments.py::test_the_weights_benchmark_prints_its_rows_and_sees_a_slower_solver",
    "tests/test_bench_instruments.py::test_the_obj_benchmark_times_both_readers_and_sees_a_slower_one",
    "tests/test_bench_instruments.py::test_the_crowd_frame_sees_a_slower_skinning_pass_and_the_bounds_are_this_machines",
    "tests/test_bench_instruments.py::test_the_morph_benchmark_prints_both_paths_and_sees_a_slower_morph_pass",
    "tests/test_bench_instruments.py::test_the_physics_benchmark_prints_both_engines_and_the_scene_and_sees_a_slower_step",
)


@pytest.mark.slow
def test_the_tests_that_depend_on_time_pass_three_times_in_a_row_with_both_cores_busy():
    loops = busy_loops(2)
    try:
        for round in range(1, 4):
            run = subprocess.run([sys.executable, "-m", "pytest", "-q", "-m", "", "-p", "no:cacheprovider", *TIMED],
                                 capture_output=True, text=True, cwd=ROOT, timeout=3600)
            tail = "\n".join(run.stdout.splitlines()[-15:])
            assert run.returncode == 0, f"round {round} of 3 under load:\n{tail}"
    finally:
        for loop in loops:
            loop.kill()
            loop.wait()
