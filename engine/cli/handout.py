"""``python -m engine handout LAB --out DIR`` and ``python -m engine grade DIR``: the course kit."""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

from engine.errors import EngineError


def add_parser(sub) -> None:
    p = sub.add_parser("handout", help="write a lab's student copy: the marked code replaced by stubs, with its grader")
    p.add_argument("lab", nargs="?", help="the lab (--list lists them)")
    p.add_argument("--out", type=Path, help="the new folder to write the handout into")
    p.add_argument("--list", action="store_true", help="list the labs")
    p.set_defaults(run=run_handout)
    g = sub.add_parser("grade", help="run a lab's checks on a student's folder and print a table")
    g.add_argument("folder", type=Path, help="a student's copy of the handout, or with --class a class's submissions")
    g.add_argument("--class", dest="whole_class", action="store_true",
                   help="FOLDER holds a class's submissions (folders or zips): grade each, write grades.csv and reports/")
    g.add_argument("--jobs", type=int, default=None,
                   help="with --class: submissions graded at once (default: the idle cores, as memory allows)")
    g.add_argument("--unsafe", action="store_true",
                   help="with --class: grade even where bubblewrap cannot isolate the students' code")
    g.add_argument("--format", choices=("table", "gradescope"), default="table",
                   help="gradescope: print the results.json that Gradescope's autograder reads")
    g.set_defaults(run=run_grade)


def run_handout(args) -> int:
    from engine.course.handout import make_handout
    from engine.course.labs import LABS
    if args.list:
        for lab in LABS.values():
            print(f"{lab.name:<10} {lab.title} ({', '.join(lab.files)}: {', '.join(lab.pieces)})")
        return 0
    if args.lab is None or args.out is None:
        raise EngineError("handout takes a lab and --out DIR (python -m engine handout --list lists the labs)")
    written = make_handout(args.lab, args.out)
    print(f"wrote {args.out} ({len(written)} files): the {args.lab} lab's handout; python -m engine grade {args.out}")
    return 0


def gradescope_results(checks, submission) -> dict:
    """The checks as Gradescope's autograder ``results.json``: one test a check, one point each, the submission rule
    in the top-level output."""
    tests = [{"name": f"{c.piece}: {c.case}", "score": 1.0 if c.passed else 0.0, "max_score": 1.0,
              "status": "passed" if c.passed else "failed", "output": c.message or "ok", "visibility": "visible"}
             for c in checks]
    rules = "; ".join(f"{c.case}: {'ok' if c.passed else c.message}" for c in submission)
    return {"score": float(sum(t["score"] for t in tests)), "max_score": float(len(tests)),
            "output": f"submission rules: {rules}", "visibility": "visible", "stdout_visibility": "hidden",
            "tests": tests}


def run_grade(args) -> int:
    """Grade a student's copy: this engine makes the reference results and judges; the student's code runs in a
    child process (:class:`~engine.course.sandbox.Sandbox`), each call under a time and memory limit."""
    import importlib

    from engine.course import confinement
    from engine.course.labs import LABS
    from engine.course.reference_timing import reference_limits
    from engine.course.sandbox import Sandbox
    folder = args.folder
    if args.whole_class:
        from engine.course.classroom import grade_class
        results = grade_class(folder, jobs=args.jobs, unsafe=args.unsafe)
        for r in results:
            print(f"{r.entry:<24} {r.student or '(no name)':<20} {r.number or '(no number)':<12} {r.score:>2}/{r.total:<2} "
                  f"{r.mistakes[0] if r.mistakes else ''}")
        print(f"wrote {folder / 'grades.csv'} and {len(results)} reports in {folder / 'reports'}")
        return 0
    if not folder.is_dir():
        raise EngineError(f"{folder}: no such folder" if not folder.exists() else f"{folder}: not a folder")
    settings = folder / "engine" / "course" / "settings.py"
    named = re.search(r"^LAB: str \| None = '(\w+)'", settings.read_text(), re.M) if settings.exists() else None
    if named is None or named.group(1) not in LABS:
        raise EngineError(f"{folder}: not a lab handout (its engine/course/settings.py names no lab)")
    lab = LABS[named.group(1)]
    grader = importlib.import_module(lab.grader)
    reference = grader.reference_data()  # made here, by this engine: the student's copy cannot change it
    confine = confinement.unavailable() is None
    if not confine and args.format == "table":
        print(f"note: {confinement.unavailable()}; grading without isolation", file=sys.stderr)
    limits = reference_limits(grader, reference, confine)
    with Sandbox(folder, limits=limits, confine=confine) as student:
        checks = grader.run_checks(reference, student)
    submission = grader.signature_checks(folder, lab.files)
    if not checks:
        raise EngineError(f"{folder}: no check ran, so there is no score")
    if args.format == "gradescope":
        print(json.dumps(gradescope_results(checks, submission), indent=1))
        return 0
    print(f"{'piece':<16} | {'case':<39} | {'result':<6} | what went wrong")
    print("-" * 100)
    for c in checks:
        print(f"{c.piece:<16} | {c.case:<39} | {'pass' if c.passed else 'FAIL':<6} | {c.message}")
    passed = sum(c.passed for c in checks)
    print(f"\nscore: {passed}/{len(checks)} checks")
    for c in submission:
        print(f"submission rules, {c.case}: {'ok' if c.passed else c.message}")
    for line in student.refused:
        print(f"sandbox: {line}")
    return 0 if passed == len(checks) else 1
