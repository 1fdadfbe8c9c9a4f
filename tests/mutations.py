"""Deliberate faults the suite must catch: ``python -m tests.mutations`` applies each to a copy of the project and
runs the tests that guard it; every one must fail. A fault the tests let through is a test that cannot fail."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
COPIED = ("engine", "game", "tests", "assets", "shaders", "pyproject.toml")


@dataclass(frozen=True)
class Mutation:
    name: str
    path: str
    before: str
    after: str
    tests: tuple[str, ...]
    marks: str = "not slow"  # which of those tests run (a guard marked slow is named with "" here)


MUTATIONS = (
    Mutation("the inverse bind not inverted", "engine/animation/clip.py",
             "        self.inverse_bind = invert_affine(self.bind_world)", "        self.inverse_bind = self.bind_world.copy()",
             ("tests/test_skinning.py",)),
    Mutation("the lab's skinning matrix without the inverse", "engine/skinning/equation.py",
             "    return world @ np.linalg.inv(bind)", "    return world @ bind",
             ("tests/test_skinning.py",)),
    Mutation("one crowd member's time frozen", "engine/animation/playback_batch.py",
             "        self.clock[rows] += dt\n        moving = np.flatnonzero(rows & self.playing)",
             "        self.clock[rows] += dt\n        moving = np.flatnonzero(rows & self.playing)[1:]",
             ("tests/test_crowd.py",)),
    Mutation("the crowd search off by one", "engine/cli/crowd_search.py",
             "            return limit, ms", "            return limit - 1, ms",
             ("tests/test_bench_instruments.py",)),
    Mutation("a benchmark timing an empty function", "engine/cli/bench_weights.py",
             "        start = time.perf_counter()\n        compute_weights(points, faces, skeleton)",
             "        compute_weights(points, faces, skeleton)\n        start = time.perf_counter()",
             ("tests/test_bench_instruments.py::test_the_weights_benchmark_prints_its_rows_and_sees_a_slower_solver",),
             marks=""),
    Mutation("a scene file's prop ignored", "engine/gameplay/playable.py",
             'p["size"]) for p in game.props\n', 'p["size"]) for p in game.props[1:]\n',
             ("tests/test_collision.py", "tests/test_scene_file.py")),
)


def caught(mutation: Mutation, folder: Path) -> tuple[bool, str]:
    """Apply ``mutation`` to a fresh copy in ``folder`` and run its tests there: (they failed, the last lines)."""
    if folder.exists():
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    for name in COPIED:
        source = ROOT / name
        if source.is_dir():
            shutil.copytree(source, folder / name, ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
        else:
            shutil.copy2(source, folder / name)
    target = folder / mutation.path
    text = target.read_text()
    if mutation.before not in text:
        raise SystemExit(f"{mutation.name}: {mutation.path} no longer holds the line to change; update the mutation")
    target.write_text(text.replace(mutation.before, mutation.after, 1))
    env = {**os.environ, "PYTHONPATH": str(folder)}
    run = subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", "-m", mutation.marks,
                          *mutation.tests],
                         cwd=folder, env=env, capture_output=True, text=True, timeout=1800)
    return run.returncode != 0, "\n".join((run.stdout + run.stderr).strip().splitlines()[-3:])


def main() -> int:
    missed = 0
    with tempfile.TemporaryDirectory(prefix="mutations_") as tmp:
        for k, mutation in enumerate(MUTATIONS):
            failed, tail = caught(mutation, Path(tmp) / str(k))
            print(f"{'caught' if failed else 'MISSED'}  {mutation.name}  ({', '.join(mutation.tests)})", flush=True)
            missed += not failed
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
