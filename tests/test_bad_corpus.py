"""Every file of ``tests/data/bad`` gives exit 1 and one line naming it, in bounded time and memory, and no output."""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from tests.bad_corpus import BAD, build
from tests.conftest import ROOT

CASES = json.loads((BAD / "cases.json").read_text())
MEMORY_LIMIT = 3 << 30  # address space; numba and Mesa reserve much more than they touch, so not less
TIMEOUT = 90.0


def limited_run(command: list[str], timeout: float = TIMEOUT) -> subprocess.CompletedProcess:
    """``command`` in a child process whose address space is capped, killed after ``timeout`` seconds."""
    def limit():
        import resource
        resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))
    return subprocess.run(command, capture_output=True, text=True, cwd=ROOT, timeout=timeout, preexec_fn=limit)


def case_id(case: dict) -> str:
    return ("game " if case.get("game") else "") + " ".join(a for a in case["args"] if "{" in a or a.startswith("--f"))


def run_case(case: dict) -> tuple[subprocess.CompletedProcess, list[str]]:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out"
        args = [a.replace("{bad}", str(BAD)).replace("{out}", str(out)) for a in case["args"]]
        module = "game" if case.get("game") else "engine"
        run = limited_run([sys.executable, "-m", module, *args])
        left = sorted(p.name for p in Path(tmp).rglob("*"))
    return run, left


@pytest.fixture(scope="module")
def results() -> dict[int, tuple[subprocess.CompletedProcess, list[str]]]:
    with ThreadPoolExecutor(4) as pool:
        return dict(enumerate(pool.map(run_case, CASES)))


def test_the_corpus_is_what_its_script_writes():
    on_disk = {p.name: p.read_bytes() for p in BAD.iterdir() if p.is_file()}
    assert on_disk == build(), "run python -m tests.bad_corpus"


@pytest.mark.parametrize("index", range(len(CASES)), ids=[case_id(c) for c in CASES])
@pytest.mark.slow
def test_a_bad_file_is_one_line_naming_it(results, index):
    case = CASES[index]
    run, left = results[index]
    lines = [line for line in run.stderr.strip().splitlines() if not line.startswith("warning:")]
    assert run.returncode == 1, run.stderr  # an argument or a file: the user's mistake either way
    assert len(lines) == 1, run.stderr
    assert case["names"] in lines[0] and case["phrase"] in lines[0], lines[0]
    assert "internal error" not in lines[0]
    assert left == [], f"output left behind: {left}"
