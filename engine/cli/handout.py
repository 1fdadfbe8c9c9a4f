"""``python -m engine handout LAB --out DIR`` and ``python -m engine grade DIR``: the course kit."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

from engine.errors import EngineError


def add_parser(sub) -> None:
    p = sub.add_parser("handout", help="write a lab's student copy: the marked code replaced by stubs, with its grader")
    p.add_argument("lab", help="the lab (skinning)")
    p.add_argument("--out", type=Path, required=True)
    p.set_defaults(run=run_handout)
    g = sub.add_parser("grade", help="run a lab's checks on a student's folder and print a table")
    g.add_argument("folder", type=Path)
    g.set_defaults(run=run_grade)


def run_handout(args) -> int:
    from engine.course.handout import make_handout
    written = make_handout(args.lab, args.out)
    print(f"wrote {args.out} ({len(written)} files): the {args.lab} lab's handout; python -m engine grade {args.out}")
    return 0


def run_grade(args) -> int:
    from engine.course.labs import LABS
    folder = args.folder
    settings = folder / "engine" / "course" / "settings.py"
    named = re.search(r"^LAB: str \| None = '(\w+)'", settings.read_text(), re.M) if settings.exists() else None
    if named is None or named.group(1) not in LABS or not (folder / "tests" / "lab_reference.npz").exists():
        raise EngineError(f"{folder}: not a lab handout (its engine/course/settings.py names no lab, or "
                          "tests/lab_reference.npz is missing)")
    env = {**os.environ, "PYTHONPATH": str(folder.resolve())}  # the student's engine, not this one
    run = subprocess.run([sys.executable, "-m", LABS[named.group(1)].grader, "--json", str(folder.resolve())],
                         cwd=folder, env=env, capture_output=True, text=True, timeout=600)
    try:
        report = json.loads(run.stdout.strip().splitlines()[-1])
    except (json.JSONDecodeError, IndexError):
        raise EngineError(f"{folder}: the grader could not run the student's code: "
                          f"{(run.stderr.strip().splitlines() or ['no output'])[-1]}") from None
    checks, submission = report["checks"], report["submission"]
    print(f"{'piece':<16} | {'case':<39} | {'result':<6} | what went wrong")
    print("-" * 100)
    for c in checks:
        print(f"{c['piece']:<16} | {c['case']:<39} | {'pass' if c['passed'] else 'FAIL':<6} | {c['message']}")
    passed = sum(c["passed"] for c in checks)
    print(f"\nscore: {passed}/{len(checks)} checks")
    for c in submission:
        print(f"submission rules, {c['case']}: {'ok' if c['passed'] else c['message']}")
    return 0 if passed == len(checks) else 1
