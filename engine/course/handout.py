"""Handouts: a student's copy of the project with a lab's marked regions replaced by stubs, and its grader.

Marked regions (``# lab-solution: begin LAB/PIECE`` … ``# lab-solution: end``, see :mod:`engine.course.labs`)
become ``raise NotImplementedError(<the piece's instruction>)`` at the same indentation; the copy's
``engine/course/settings.py`` says it is a handout, and it gets the lab's README, its test file and the
reference results the grader compares with.
"""

from __future__ import annotations

import importlib
import re
import shutil
from pathlib import Path

from engine.course.labs import LABS, Lab
from engine.errors import EngineError
from engine.formats.files import atomic_write_text, staged_folder

ROOT = Path(__file__).resolve().parents[2]
COPIED = ("pyproject.toml", "engine", "game", "shaders", "assets")
SKIPPED = {"__pycache__", ".pytest_cache", "screenshots"}
BEGIN = re.compile(r"^(?P<indent>\s*)# lab-solution: begin (?P<lab>\w+)/(?P<piece>\w+)\s*$")
END = re.compile(r"^\s*# lab-solution: end\s*$")


def stubbed(text: str, lab: Lab, where: str) -> tuple[str, list[str]]:
    """``text`` with the lab's regions replaced by stubs; the pieces replaced."""
    out, pieces, inside = [], [], None
    for number, line in enumerate(text.splitlines(keepends=True), 1):
        begin = BEGIN.match(line)
        if begin and begin["lab"] == lab.name:
            if begin["piece"] not in lab.pieces:
                raise EngineError(f"{where}:{number}: lab {lab.name!r} has no piece {begin['piece']!r}")
            inside = begin
            message = f"{lab.name} lab, {where} {begin['piece']}: {lab.pieces[begin['piece']]}"
            out.append(f"{begin['indent']}# {lab.name} lab: write this part (the docstring above has the formula)\n")
            out.append(f"{begin['indent']}raise NotImplementedError({message!r})\n")
            pieces.append(begin["piece"])
        elif inside is not None and END.match(line):
            inside = None
        elif inside is None:
            out.append(line)
    if inside is not None:
        raise EngineError(f"{where}: the region {inside['piece']!r} has no '# lab-solution: end'")
    return "".join(out), pieces


def make_handout(lab_name: str, out: Path) -> list[Path]:
    """Write the student copy for ``lab_name`` into ``out`` (all or nothing); returns the files written."""
    if lab_name not in LABS:
        raise EngineError(f"no lab {lab_name!r}; the labs are {', '.join(LABS)}")
    lab = LABS[lab_name]
    out = Path(out)
    if out.exists() and any(out.iterdir()):
        raise EngineError(f"{out}: the folder is not empty; give a new folder for the handout")
    found: list[str] = []
    with staged_folder(out) as staged:
        stage = staged.path
        for name in COPIED:
            source = ROOT / name
            if source.is_dir():
                shutil.copytree(source, stage / name, ignore=lambda d, names: [n for n in names if n in SKIPPED])
            else:
                shutil.copy2(source, stage / name)
        for path in sorted((stage / "engine").rglob("*.py")) + sorted((stage / "game").rglob("*.py")):
            where = str(path.relative_to(stage))
            text, pieces = stubbed(path.read_text(), lab, where)
            if pieces:
                path.write_text(text)
                found += pieces
        missing = set(lab.pieces) - set(found)
        if missing:
            raise EngineError(f"lab {lab.name!r}: no marked region for {', '.join(sorted(missing))}")
        atomic_write_text(stage / "pyproject.toml", handout_pyproject((ROOT / "pyproject.toml").read_text()))
        settings = (ROOT / "engine" / "course" / "settings.py").read_text()
        settings = settings.replace("HANDOUT = False", "HANDOUT = True").replace("LAB: str | None = None",
                                                                                 f"LAB: str | None = {lab.name!r}")
        atomic_write_text(stage / "engine" / "course" / "settings.py", settings)
        (stage / "tests").mkdir()
        importlib.import_module(lab.grader).make_reference(stage / "tests" / "lab_reference.npz")
        atomic_write_text(stage / "tests" / f"test_lab_{lab.name}.py", TEST_FILE.format(lab=lab.name, grader=lab.grader))
        atomic_write_text(stage / "README.md", readme(lab))
        staged.asked.extend(p.name for p in stage.iterdir())
    return sorted(p for p in out.rglob("*") if p.is_file())


def handout_pyproject(text: str) -> str:
    """The project's pyproject.toml for a student: its one test dependency is pytest (not the benchmark's peers)."""
    return re.sub(r"^test = \[.*\]$", 'test = ["pytest>=7"]', text, flags=re.M)


TEST_FILE = '''"""The {lab} lab's checks: run them with  python -m pytest -q  (or  python -m engine grade .)."""

from pathlib import Path

import pytest

from {grader} import load_reference, run_checks

CHECKS = run_checks(load_reference(Path(__file__).with_name("lab_reference.npz")))


@pytest.mark.parametrize("check", CHECKS, ids=[f"{{c.piece}}: {{c.case}}" for c in CHECKS])
def test_lab(check):
    assert check.passed, check.message
'''


def readme(lab: Lab) -> str:
    files = ", ".join(f"`{f}`" for f in lab.files)
    pieces = "\n".join(f"- `{piece}`: {text}" for piece, text in lab.pieces.items())
    return f"""# Lab: {lab.title}

{lab.intro}

## What to write

In {files}, each function whose body raises `NotImplementedError`:

{pieces}

Every function's docstring says what it takes and returns. Put your name and student number in a comment
at the top of each file you edit.

## Run it

    python3 -m venv .venv && . .venv/bin/activate && pip install -e '.[test]'
    python -m game view                 # the sample character (a window); headless: add --headless --screenshot out.png
    python -m pytest -q                  # the checks
    python -m engine grade .             # the checks as a table, with what went wrong in plain words

Until your functions are written the character stands in its bind pose and the demo says which part is
missing. The demo draws with your code only (the tree path: one call per joint).
"""
