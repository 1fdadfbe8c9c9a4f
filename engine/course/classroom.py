"""A whole class at once: ``python -m engine grade SUBMISSIONS/ --class``.

Each entry of the folder is one student's submission, a folder or a zip as students hand them in, holding the
lab's files at their handout paths (``engine/skinning/equation.py``) or flat (``equation.py``). Each is laid
over a fresh copy of the handout (made by this engine) and graded there by the sandbox (every call of the
student's code in a child process, inside bubblewrap, under a CPU time and a memory limit), several at once.
The limits are multiples of the project's own solution's CPU time, measured first in the same run. A
submission that hangs, crashes, ends the interpreter or allocates without bound gets a line that says so; it
never stops the run. One that tries to get out of its folder gets a line for each kind of thing refused. The
names and student numbers come from the files' header comments (the lab's rule).
"""

from __future__ import annotations

import csv
import io
import os
import re
import shutil
import sys
import tempfile
import zipfile
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

from engine.errors import EngineError

MAX_FILE = 1 << 20  # bytes of one submitted source file
MEASURED = re.compile(r" \(\d+(?:\.\d+)? s\)")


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
    """The student's name and number from the first file's header comments that give either."""
    from engine.course.signature import name_and_number
    for data in files.values():
        name, number = name_and_number(data.decode("utf-8", "replace"))
        if name or number:
            return name, number
    return "", ""


def default_jobs() -> int:
    """Submissions at once that this machine can run without starving one: its idle cores, and the memory for a
    worker each."""
    from engine.course.sandbox import MEMORY_LIMIT
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    try:
        idle = cores - os.getloadavg()[0]
    except OSError:
        idle = cores
    try:
        memory = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE") // MEMORY_LIMIT
    except (ValueError, OSError, AttributeError):
        memory = cores
    return max(1, min(cores, round(idle), memory))


def grade_one(entry: Path, handout: Path, lab, grader, reference, work: Path, limits=None, confine: bool = True,
              hidden: list[Path] | None = None) -> Graded:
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
        with Sandbox(copy, limits=limits, confine=confine, hidden=hidden) as student:
            checks = grader.run_checks(reference, student)
        refused = [f"sandbox: {line}" for line in student.refused]
        submission = grader.signature_checks(copy, lab.files)
    except (EngineError, OSError, zipfile.BadZipFile, ValueError) as exc:
        result.report = [f"not graded: {exc}"]
        result.mistakes = [f"not graded: {exc}"]
        return result
    result.total, result.score = len(checks), sum(c.passed for c in checks)
    # the table holds no measured seconds, so that a class graded twice gets the same grades.csv (the reports do)
    result.mistakes = list(dict.fromkeys(MEASURED.sub("", f"{c.piece}: {c.message}") for c in checks if not c.passed))
    result.mistakes += [f"submission rule: {c.message}" for c in submission if not c.passed] + refused
    result.report = [f"{'pass' if c.passed else 'FAIL'}  {c.piece:<16} {c.case:<40} {c.message}" for c in checks]
    result.report += [f"score: {result.score}/{result.total} checks"]
    result.report += [f"submission rules, {c.case}: {'ok' if c.passed else c.message}" for c in submission]
    result.report += refused
    return result


def grade_class(folder: Path, lab_name: str = "skinning", jobs: int | None = None, out: Path | None = None,
                unsafe: bool = False) -> list[Graded]:
    """Grade every submission in ``folder``; write ``grades.csv`` and ``reports/<entry>.txt`` into ``out``
    (default: ``folder``), showing progress on stderr. Each student's code runs inside bubblewrap; without it the
    class is refused unless ``unsafe``."""
    import importlib

    from engine.course import confinement
    from engine.course.handout import make_handout
    from engine.course.labs import LABS
    from engine.course.reference_timing import reference_limits
    from engine.formats.files import atomic_write_text
    if not folder.is_dir():
        raise EngineError(f"{folder}: no such folder" if not folder.exists() else f"{folder}: not a folder")
    why = confinement.unavailable()
    if why is not None and not unsafe:
        raise EngineError(f"{why}. Without it a student's code could read and change the other submissions: "
                          "give --unsafe to grade anyway, without isolation")
    out = folder if out is None else out
    entries = sorted(p for p in folder.iterdir() if (p.is_dir() and p.name != "reports") or p.suffix == ".zip")
    if not entries:
        raise EngineError(f"{folder}: no submissions in it (folders or zips)")
    lab = LABS[lab_name]
    grader = importlib.import_module(lab.grader)
    reference = grader.reference_data()
    jobs = default_jobs() if jobs is None else max(1, jobs)
    results: list[Graded] = []
    with tempfile.TemporaryDirectory(prefix="class_") as tmp:
        hidden = [folder.resolve(), out.resolve(), Path(tmp).resolve()]
        print("timing the project's own solution on this machine (the limits are multiples of it)...",
              file=sys.stderr, flush=True)
        limits = reference_limits(grader, reference, why is None, hidden)
        handout = Path(tmp) / "handout"
        make_handout(lab_name, handout)
        with ThreadPoolExecutor(jobs) as pool:
            futures = [pool.submit(grade_one, e, handout, lab, grader, reference, Path(tmp), limits, why is None,
                                   hidden) for e in entries]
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
