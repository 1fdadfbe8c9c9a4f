"""A whole class at once: ``python -m engine grade SUBMISSIONS/ --class``.

Each entry of the folder is one student's submission, a folder or a zip as students hand them in, holding the
lab's files at their handout paths (``engine/skinning/equation.py``) or flat (``equation.py``). Each is laid
over a fresh copy of the handout (made by this engine) and graded there by the sandbox (every call of the
student's code in a child process, under a time and a memory limit), several at once. A submission that
hangs, crashes, ends the interpreter or allocates without bound gets a line that says so; it never stops the run.
The names and student numbers come from the files' header comments (the lab's rule).
"""

from __future__ import annotations

import csv
import io
import re
import shutil
import sys
import tempfile
import zipfile
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

from engine.errors import EngineError

NAME = re.compile(r"#.*\bname\s*[:=]\s*([^,#\n]+)", re.I)
NUMBER = re.compile(r"#.*\bstudent\s*(?:number|no\.?|id|#)\s*[:=#]?\s*([A-Za-z]?\d[\w-]*)", re.I)
MAX_FILE = 1 << 20  # bytes of one submitted source file


@dataclass
class Graded:
    """One submission's result: who, the score, the mistakes named, and the report's lines."""

    entry: str
    student: str = ""
    number: str = ""
    score: int = 0
    total: int = 0
    mistakes: list[str] = field(default_factory=list)
    report: list[str] = field(default_factory=list)


def submitted_files(entry: Path, files: tuple[str, ...]) -> dict[str, bytes]:
    """The lab's files in a submission (folder or zip), by their handout paths; a flat layout is matched by file
    name. Paths that leave the submission (``..``, absolute) are not read."""
    found: dict[str, bytes] = {}
    wanted = {Path(f).name: f for f in files}
    if entry.is_dir():
        read = {p.relative_to(entry).as_posix(): p.read_bytes()[:MAX_FILE + 1] for p in entry.rglob("*.py")
                if p.is_file() and Path(p.name).name in wanted}
    elif zipfile.is_zipfile(entry):
        with zipfile.ZipFile(entry) as archive:
            read = {i.filename: archive.open(i).read(MAX_FILE + 1) for i in archive.infolist()
                    if not i.is_dir() and not i.filename.startswith("/") and ".." not in Path(i.filename).parts
                    and Path(i.filename).name in wanted}
    else:
        raise EngineError(f"{entry}: a submission is a folder or a zip")
    for name, data in sorted(read.items(), key=lambda kv: kv[0].count("/")):
        target = next((f for f in files if name == f or name.endswith("/" + f)), None) or wanted.get(Path(name).name)
        if target is not None and target not in found:
            if len(data) > MAX_FILE:
                raise EngineError(f"{entry}: {name} is larger than {MAX_FILE >> 20} MB")
            found[target] = data
    return found


def who(files: dict[str, bytes]) -> tuple[str, str]:
    """The student's name and number from the first file's header comments (the first 15 lines)."""
    for data in files.values():
        head = "\n".join(data.decode("utf-8", "replace").splitlines()[:15])
        name, number = NAME.search(head), NUMBER.search(head)
        if name or number:
            return (name.group(1).strip() if name else ""), (number.group(1) if number else "")
    return "", ""


def grade_one(entry: Path, handout: Path, lab, grader, reference, work: Path) -> Graded:
    """Grade one submission in a copy of the handout; every failure is said in the result, never raised."""
    from engine.course.sandbox import Sandbox
    result = Graded(entry.name)
    try:
        files = submitted_files(entry, lab.files)
        if not files:
            raise EngineError(f"none of {', '.join(lab.files)} is in it")
        result.student, result.number = who(files)
        copy = work / re.sub(r"\W+", "_", entry.stem)
        shutil.copytree(handout, copy)
        for target, data in files.items():
            (copy / target).write_bytes(data)
        with Sandbox(copy) as student:
            checks = grader.run_checks(reference, student)
        submission = grader.signature_checks(copy, lab.files)
    except (EngineError, OSError, zipfile.BadZipFile, ValueError) as exc:
        result.report = [f"not graded: {exc}"]
        result.mistakes = [f"not graded: {exc}"]
        return result
    result.total, result.score = len(checks), sum(c.passed for c in checks)
    result.mistakes = list(dict.fromkeys(f"{c.piece}: {c.message}" for c in checks if not c.passed))
    result.mistakes += [f"submission rule: {c.message}" for c in submission if not c.passed]
    result.report = [f"{'pass' if c.passed else 'FAIL'}  {c.piece:<16} {c.case:<40} {c.message}" for c in checks]
    result.report += [f"score: {result.score}/{result.total} checks"]
    result.report += [f"submission rules, {c.case}: {'ok' if c.passed else c.message}" for c in submission]
    return result


def grade_class(folder: Path, lab_name: str = "skinning", jobs: int = 2, out: Path | None = None) -> list[Graded]:
    """Grade every submission in ``folder``; write ``grades.csv`` and ``reports/<entry>.txt`` into ``out``
    (default: ``folder``), showing progress on stderr."""
    import importlib

    from engine.course.handout import make_handout
    from engine.course.labs import LABS
    from engine.formats.files import atomic_write_text
    if not folder.is_dir():
        raise EngineError(f"{folder}: no such folder" if not folder.exists() else f"{folder}: not a folder")
    out = folder if out is None else out
    entries = sorted(p for p in folder.iterdir() if (p.is_dir() and p.name != "reports") or p.suffix == ".zip")
    if not entries:
        raise EngineError(f"{folder}: no submissions in it (folders or zips)")
    lab = LABS[lab_name]
    grader = importlib.import_module(lab.grader)
    reference = grader.reference_data()
    results: list[Graded] = []
    with tempfile.TemporaryDirectory(prefix="class_") as tmp:
        handout = Path(tmp) / "handout"
        make_handout(lab_name, handout)
        with ThreadPoolExecutor(max(1, jobs)) as pool:
            futures = [pool.submit(grade_one, e, handout, lab, grader, reference, Path(tmp)) for e in entries]
            for done, future in enumerate(futures, 1):
                results.append(future.result())
                bar = "#" * (20 * done // len(futures))
                print(f"\rgrading [{bar:<20}] {done}/{len(futures)}", end="", file=sys.stderr, flush=True)
        print(file=sys.stderr)
    table = io.StringIO()
    writer = csv.writer(table)
    writer.writerow(["submission", "student", "number", "score", "max", "mistakes"])
    for r in results:
        writer.writerow([r.entry, r.student, r.number, r.score, r.total, " | ".join(r.mistakes)])
    (out / "reports").mkdir(parents=True, exist_ok=True)
    for r in results:
        safe = re.sub(r"[^\w.-]+", "_", r.entry)
        atomic_write_text(out / "reports" / f"{safe}.txt",
                          f"{r.entry}: {r.student or '(no name)'}, {r.number or '(no student number)'}\n"
                          + "\n".join(r.report) + "\n")
    atomic_write_text(out / "grades.csv", table.getvalue())
    return results
