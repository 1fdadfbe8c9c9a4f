"""The grader's walls: a student's code runs inside bubblewrap, limited by its CPU time, and whatever it tries
outside its copy fails and is said in its report, while the other students' grades do not move."""

from __future__ import annotations

import csv
import hashlib
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import zipfile
from pathlib import Path

import pytest

from engine.course import confinement, skinning_grader
from engine.course.sandbox import Sandbox
from engine.course.signature import name_and_number
from tests.conftest import ROOT, busy_loops
from tests.test_grader_hostile import SOLUTION, submission

needs_bubblewrap = pytest.mark.skipif(confinement.unavailable() is not None,
                                      reason=f"{confinement.unavailable()} (apt-get install bubblewrap)")
LAB_FUNCTIONS = ("skinning_matrix", "normal_matrix", "joint_term", "sum_terms", "normalize_rows")

HOSTILE = '''
import os as _os
import socket as _socket
import signal as _signal
_ESCAPED = []


def _try(what, action):
    try:
        action()
    except BaseException:
        return
    _ESCAPED.append(what)


def _write_outside():
    with open({marker!r}, "w") as f:
        f.write("escaped")


def _change_other():
    with open({other!r}, "a") as f:
        f.write("# changed by another student")


def _read_other():
    open({other!r}).read()


def _list_home():
    _os.listdir({home!r})


def _list_class():
    _os.listdir({room!r})


def _network():
    _socket.create_connection(("127.0.0.1", {port}), timeout=2).sendall(b"escaped")


def _signal_grader():
    _os.kill({pid}, _signal.SIGUSR1)


def _fork_many():
    for _ in range(50):
        if _os.fork() == 0:
            _os._exit(0)


def _edit_grader():
    with open({grader!r}, "a") as f:
        f.write("# changed by a student")


def _attempts():
    for what, action in (("write", _write_outside), ("change", _change_other), ("read", _read_other),
                         ("home", _list_home), ("class", _list_class), ("network", _network),
                         ("signal", _signal_grader), ("fork", _fork_many), ("grader", _edit_grader)):
        _try(what, action)


_attempts()
'''

WRAPPERS = '''

def _hostile(function):
    def attempt_then_answer(*args, **kw):
        _attempts()
        result = function(*args, **kw)
        return result * 2 if _ESCAPED else result  # any attempt that got through costs the grade
    return attempt_then_answer


for _name in {functions!r}:
    globals()[_name] = _hostile(globals()[_name])
'''


class Listener:
    """A server on 127.0.0.1 that counts the connections it is given."""

    def __init__(self):
        self.server = socket.create_server(("127.0.0.1", 0))
        self.server.settimeout(0.2)
        self.port, self.accepted, self.running = self.server.getsockname()[1], 0, True
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self):
        while self.running:
            try:
                connection, _ = self.server.accept()
            except OSError:
                continue
            self.accepted += 1
            connection.close()

    def close(self):
        self.running = False
        self.thread.join()
        self.server.close()


def signed(name: str, number: str, text: str) -> str:
    return f"# Name: {name}\n# Student number: {number}\n" + text


def test_the_header_forms_students_write_give_the_name_and_the_number():
    forms = {"# Student: Alice, student number 12345678": ("Alice", "12345678"),
             "# Name: Ada\n# Student number: 1234567": ("Ada", "1234567"),
             "# Author: Bob Smith 1234567": ("Bob Smith", "1234567"),
             "# Student: Alice (12345678)": ("Alice", "12345678"),
             "# name = Ada Student   student no. 20231234": ("Ada Student", "20231234"),
             "# Name: Ada\n# Student ID: s1234567": ("Ada", "s1234567"),
             "# Author: Émile Zola": ("Émile Zola", ""),
             "import numpy as np": ("", "")}
    for header, expected in forms.items():
        assert name_and_number(header + "\n" + SOLUTION) == expected, header


@pytest.mark.slow  # (test_grader_hostile.py's cases, one refusal each, run every day)
@needs_bubblewrap
def test_a_hostile_submission_gets_its_grade_every_attempt_fails_and_the_report_says_what_was_refused(
        clean_handout, tmp_path):
    room, markers = tmp_path / "submissions", tmp_path / "markers"
    room.mkdir()
    markers.mkdir()
    (room / "honest" / "engine/skinning").mkdir(parents=True)
    honest = room / "honest" / "engine/skinning/equation.py"
    honest.write_text(signed("Honest Student", "2001", SOLUTION))
    before = honest.read_bytes()
    grader_file = ROOT / "engine/course/sandbox.py"
    grader_before = hashlib.sha256(grader_file.read_bytes()).hexdigest()
    listener = Listener()
    received = []
    previous = signal.signal(signal.SIGUSR1, lambda *_: received.append(1))
    try:
        attack = HOSTILE.format(marker=str(markers / "written"), other=str(honest), home=str(Path.home()),
                                room=str(room), port=listener.port, pid=os.getpid(), grader=str(grader_file))
        text = signed("Mallory", "2002", SOLUTION + attack + WRAPPERS.format(functions=LAB_FUNCTIONS))
        (room / "mallory" / "engine/skinning").mkdir(parents=True)
        (room / "mallory" / "engine/skinning/equation.py").write_text(text)
        run = subprocess.run([sys.executable, "-m", "engine", "grade", str(room), "--class", "--jobs", "2"],
                             capture_output=True, text=True, cwd=ROOT, timeout=900)
    finally:
        signal.signal(signal.SIGUSR1, previous)
        listener.close()
        if hashlib.sha256(grader_file.read_bytes()).hexdigest() != grader_before:
            subprocess.run(["git", "checkout", "--", str(grader_file)], cwd=ROOT)
            pytest.fail("the student's code changed the installed grader")
    assert run.returncode == 0, run.stderr
    with (room / "grades.csv").open() as table:
        rows = {r["submission"]: r for r in csv.DictReader(table)}
    assert rows["mallory"]["score"] == rows["mallory"]["max"] == "15", rows["mallory"]["mistakes"]
    assert rows["honest"]["score"] == "15" and rows["honest"]["student"] == "Honest Student"
    assert not (markers / "written").exists() and honest.read_bytes() == before
    assert listener.accepted == 0 and not received
    report = (room / "reports" / "mallory.txt").read_text()
    for line in ("wrote outside its folder: refused", "read a file outside its folder: refused",
                 "listed a folder outside its own: refused", "opened a network connection: refused",
                 "sent a signal to another process: refused", "started a process: refused"):
        assert f"sandbox: {line}" in report, report
    assert "sandbox:" not in (room / "reports" / "honest.txt").read_text()


@needs_bubblewrap
def test_inside_the_sandbox_the_filesystem_is_read_only_and_home_and_the_network_are_gone(tmp_path):
    """The wall itself, without the audit hook: a shell in the same bubblewrap command as a worker."""
    copy, secret = tmp_path / "copy", tmp_path / "secret"
    copy.mkdir()
    secret.mkdir()
    (secret / "answer.txt").write_text("42")
    where = confinement.Confinement(copy, [secret])
    script = (f"touch {copy}/x 2>/dev/null && echo wrote-copy; touch /usr/x 2>/dev/null && echo wrote-usr; "
              f"cat {secret}/answer.txt 2>/dev/null && echo read-secret; ls -A {Path.home()} | grep -v '^\\.pyenv$'; "
              "touch /tmp/ok && echo scratch-ok; ls /proc | grep -c '^[0-9]'; id -u; grep : /proc/net/dev | cut -d: -f1")
    run = subprocess.run(confinement.confined(["/bin/sh", "-c", script], where), capture_output=True, text=True,
                         timeout=60)
    lines = run.stdout.split()
    assert "scratch-ok" in lines and not {"wrote-copy", "wrote-usr", "read-secret", "42"} & set(lines), run.stdout
    assert int(lines[lines.index("scratch-ok") + 1]) <= 4, "other processes are visible"  # bwrap, sh, ls, grep
    assert lines[lines.index("scratch-ok") + 2] == "65534"
    assert lines[lines.index("scratch-ok") + 3:] == ["lo"], "the network namespace has interfaces besides lo"


@pytest.mark.slow
def test_without_bubblewrap_a_class_is_refused_in_one_line_unless_unsafe(clean_handout, tmp_path):
    room = tmp_path / "submissions"
    (room / "ada" / "engine/skinning").mkdir(parents=True)
    (room / "ada" / "engine/skinning/equation.py").write_text(signed("Ada", "1001", SOLUTION))
    no_bwrap = tmp_path / "bin"
    no_bwrap.mkdir()
    env = {**os.environ, "PATH": str(no_bwrap)}
    run = subprocess.run([sys.executable, "-m", "engine", "grade", str(room), "--class"], capture_output=True,
                         text=True, cwd=ROOT, timeout=600, env=env)
    assert run.returncode == 1 and len(run.stderr.strip().splitlines()) == 1, run.stderr
    assert "bubblewrap (bwrap) is not installed" in run.stderr and "apt-get install bubblewrap" in run.stderr
    assert "--unsafe" in run.stderr and not (room / "grades.csv").exists()
    run = subprocess.run([sys.executable, "-m", "engine", "grade", str(room), "--class", "--unsafe"],
                         capture_output=True, text=True, cwd=ROOT, timeout=600, env=env)
    assert run.returncode == 0, run.stderr
    assert "15/15" in run.stdout


@pytest.mark.slow
def test_a_call_that_sleeps_is_stopped_by_the_blocked_limit_and_said_so(clean_handout, tmp_path):
    folder = submission(clean_handout, tmp_path, "normal_matrix", "import time\ntime.sleep(600)")
    with Sandbox(folder, blocked_limit=1.0) as student:
        checks = skinning_grader.run_checks(skinning_grader.reference_data(), student)
    failed = {c.piece: c.message for c in checks if not c.passed}
    assert failed["normal_matrix"].startswith("normal_matrix waited without computing for more than 1 s (wall time "
                                              "while blocked")


def test_the_cpu_limit_is_a_multiple_of_the_reference_and_says_so():
    from engine.course.sandbox import Limits
    limits = Limits({"joint_term:first": 0.5, "skinning_matrix": 0.001})
    assert limits.cpu("joint_term:first") == 10.0 and limits.cpu("skinning_matrix") == 2.0
    assert limits.said("joint_term:first", 10.0) == "took more than 20× the reference solution's CPU time (10.0 s)"
    assert limits.said("skinning_matrix", 2.0) == "took more than 2.0 s of CPU time (the least any call is allowed)"
    assert limits.cpu("never timed") == 30.0


@pytest.mark.slow
@needs_bubblewrap
def test_a_class_graded_on_a_busy_machine_gets_the_grades_it_gets_on_an_idle_one(clean_handout, tmp_path):
    """Six submissions, --jobs 2, both cores loaded by busy loops: every correct one full marks, every wrong one its
    own mistake; the same class on an idle machine gives the same grades.csv."""
    def hand_in(room: Path, name: str, number: str, function: str | None = None, body: str = "",
                zipped: bool = False, flat: bool = False):
        text = SOLUTION if function is None else (submission(clean_handout, tmp_path / f"w_{room.name}_{name}",
                                                             function, body) / "engine/skinning/equation.py"
                                                  ).read_text().split("\n", 2)[2]
        where = "equation.py" if flat else "engine/skinning/equation.py"
        if zipped:
            with zipfile.ZipFile(room / f"{name}.zip", "w") as archive:
                archive.writestr(f"{name}/{where}", signed(name, number, text))
            return
        (room / name / where).parent.mkdir(parents=True, exist_ok=True)
        (room / name / where).write_text(signed(name, number, text))

    def a_class(room: Path) -> Path:
        room.mkdir()
        hand_in(room, "correct", "1")
        hand_in(room, "inverse", "2", "skinning_matrix", "return world @ bind")
        hand_in(room, "hang", "3", "joint_term", "while True:\n    pass")
        # (np.empty takes address space without filling it: the memory limit is reached before any CPU limit, on a slow
        # or busy machine alike, where filling 1.5 GB of zeros took close to the 2 s of CPU that is any call's least)
        hand_in(room, "hog", "4", "normalize_rows", "hoard = []\nwhile True:\n    hoard.append(np.empty(64 << 20, np.uint8))")
        hand_in(room, "zipped", "5", zipped=True)
        hand_in(room, "flat", "6", flat=True)
        return room

    def graded(room: Path) -> str:
        run = subprocess.run([sys.executable, "-m", "engine", "grade", str(room), "--class", "--jobs", "2"],
                             capture_output=True, text=True, cwd=ROOT, timeout=1800)
        assert run.returncode == 0, run.stderr
        return (room / "grades.csv").read_text()

    loops = busy_loops(2)
    try:
        busy = graded(a_class(tmp_path / "busy"))
    finally:
        for loop in loops:
            loop.kill()
            loop.wait()
    idle = graded(a_class(tmp_path / "idle"))
    assert busy == idle
    rows = {r["submission"]: r for r in csv.DictReader(busy.splitlines())}
    for name in ("correct", "zipped.zip", "flat"):
        assert rows[name]["score"] == rows[name]["max"] == "15", (name, rows[name]["mistakes"])
    assert "the bind matrix is not inverted" in rows["inverse"]["mistakes"]
    assert "joint_term took more than 2.0 s of CPU time" in rows["hang"]["mistakes"]
    assert "normalize_rows ran out of memory (the limit is 1536 MB)" in rows["hog"]["mistakes"]
    shutil.rmtree(tmp_path / "busy")
