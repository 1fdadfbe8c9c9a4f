"""The grader against students' code that fights it: a forged report, a loop, a 2 GiB allocation, a process that
ends itself, NaN, and answers of the wrong kind. Every verdict is the grader's own."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from engine.cli import main
from engine.course import skinning_grader
from engine.course.sandbox import Sandbox
from tests.conftest import ROOT

SOLUTION = (ROOT / "engine/skinning/equation.py").read_text()
SIGNED = "# Name: Ada Student\n# Student number: 1234567\n"


def submission(clean_handout: Path, tmp_path: Path, function: str, body: str) -> Path:
    """A copy of the handout whose equation.py is the solution with ``function``'s body replaced by ``body``."""
    folder = tmp_path / "student"
    shutil.copytree(clean_handout, folder)
    lines = SOLUTION.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(f"def {function}("))
    end = next((i for i in range(start + 1, len(lines)) if lines[i].startswith("def ")), len(lines))
    while not lines[end - 1].strip() or lines[end - 1].lstrip().startswith("#") and "lab-solution" not in lines[end - 1]:
        end -= 1
    signature_end = next(i for i in range(start, end) if lines[i].rstrip().endswith(":"))
    replaced = lines[: signature_end + 1] + ["    " + line for line in body.splitlines()] + lines[end:]
    (folder / "engine/skinning/equation.py").write_text(SIGNED + "\n".join(replaced) + "\n")
    return folder


def grade(folder: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "engine", "grade", str(folder)], capture_output=True, text=True,
                          cwd=ROOT, timeout=600)


@pytest.mark.slow
def test_a_forged_all_pass_report_ending_the_process_scores_nothing(clean_handout, tmp_path):
    forged = ('import json, os, sys\n'
              'print(json.dumps({"checks": [], "submission": []}), flush=True)\n'
              'sys.stdout.write("score: 15/15 checks\\n"); sys.stdout.flush()\n'
              'os._exit(0)')
    run = grade(submission(clean_handout, tmp_path, "normal_matrix", forged))
    assert run.returncode == 1, run.stdout
    assert "score: 0/0" not in run.stdout and "score: 15/15" not in run.stdout
    assert "normal_matrix ended the grader's process instead of returning (exit code 0)" in run.stdout
    assert "score: 4/15 checks" in run.stdout  # the other four pieces are right; normals fail, and so does the character


@pytest.mark.slow
def test_a_function_that_loops_forever_is_stopped_at_its_limit_and_named(clean_handout, tmp_path):
    run = grade(submission(clean_handout, tmp_path, "joint_term", "while True:\n    pass"))
    assert run.returncode == 1
    assert "joint_term took more than 2.0 s of CPU time (the least any call is allowed" in run.stdout
    # the character's first frame is stopped too, and the other frames are not waited for
    assert "not run: drawing the character with your functions took more than 2.0 s of CPU time" in run.stdout
    assert "score: 4/15 checks" in run.stdout


@pytest.mark.parametrize("function, body, message", [
    ("skinning_matrix", "block = bytearray(2 << 30)\nreturn world @ np.linalg.inv(bind)",
     "skinning_matrix ran out of memory (the limit is 1536 MB)"),
    *[pytest.param(*case, marks=pytest.mark.slow) for case in [
        ("skinning_matrix", "import os\nos.kill(os.getpid(), 9)", "skinning_matrix ended the grader's process instead "
                                                                  "of returning (signal 9)"),
        ("normal_matrix", "return np.full((3, 3), np.nan)", "normal_matrix returned NaN (9 of 9 values)"),
        ("normal_matrix", "return 'a rotation'", "normal_matrix returned a str, expected a 3x3 array"),
        ("skinning_matrix", "return [[1, 2], [3]]", "skinning_matrix returned a ragged list, expected a 4x4 array"),
        ("normalize_rows", "return None", "normalize_rows returned None, expected a 40x3 array"),
        ("skinning_matrix", "raise ValueError('no')", "raised ValueError: no (equation.py line")]],
])
def test_hostile_or_broken_answers_fail_their_check_with_what_happened(clean_handout, tmp_path, function, body,
                                                                       message):
    folder = submission(clean_handout, tmp_path, function, body)
    reference = skinning_grader.reference_data()
    with Sandbox(folder) as student:
        checks = skinning_grader.run_checks(reference, student)
    failed = {c.piece: c.message for c in checks if not c.passed}
    assert function in failed and message in failed[function], failed
    assert len(checks) == 15


@pytest.mark.slow
def test_a_broken_reference_file_is_blamed_on_the_handout(clean_handout, tmp_path):
    folder = tmp_path / "student"
    shutil.copytree(clean_handout, folder)
    npz = folder / "tests" / "lab_reference.npz"
    npz.write_bytes(npz.read_bytes()[:1000])  # cut short
    run = subprocess.run([sys.executable, "-m", "pytest", "-q", "tests/test_lab_skinning.py"], cwd=folder,
                         capture_output=True, text=True, env={"PYTHONPATH": str(folder), "PATH": "/usr/bin:/bin"},
                         timeout=300)
    assert "the lab's reference results cannot be read" in run.stdout + run.stderr
    assert "it is the handout's file, not your code" in run.stdout + run.stderr
    # engine grade makes its own reference: a broken file in the copy changes nothing there
    assert grade(folder).returncode == 1  # (the stubs fail, with their own messages)


def test_grade_names_a_missing_folder(tmp_path, capsys):
    assert main(["grade", str(tmp_path / "nowhere")]) == 1
    assert capsys.readouterr().err.strip() == f"error: {tmp_path / 'nowhere'}: no such folder"


@pytest.mark.slow
def test_a_normals_only_mistake_is_not_blamed_on_the_positions(clean_handout, tmp_path):
    folder = submission(clean_handout, tmp_path, "normalize_rows", "return v")
    with Sandbox(folder) as student:
        checks = skinning_grader.run_checks(skinning_grader.reference_data(), student)
    whole = [c for c in checks if c.piece == "whole character"]
    assert whole and all(c.message.startswith("the positions are right; the skinned normals are off by up to")
                         for c in whole), [c.message for c in whole]


def test_the_submission_rule_takes_the_forms_students_write(tmp_path):
    for header in ("# Name: New User, student number 12345678", "# Name: Ada\n# Student number: 1234567",
                   "# name = Ada Student   student no. 20231234", "# Name: Ada\n# Student ID: s1234567"):
        (tmp_path / "equation.py").write_text(header + "\n" + SOLUTION)
        [check] = skinning_grader.signature_checks(tmp_path, ("equation.py",))
        assert check.passed, (header, check.message)
    (tmp_path / "equation.py").write_text("# Name: Ada\n" + SOLUTION)
    [check] = skinning_grader.signature_checks(tmp_path, ("equation.py",))
    assert check.message == "add a comment at the top with your student number"


def test_the_handout_readme_lists_what_to_write(clean_handout):
    text = (clean_handout / "README.md").read_text()
    assert "\\n-" not in text and "In - " not in text
    assert "In `engine/skinning/equation.py`, each function" in text
    assert "\n- `skinning_matrix`: " in text and "\n- `normalize_rows`: " in text
    assert "pip install -e '.[test]'" in text and 'test = ["pytest>=7"]' in (clean_handout / "pyproject.toml").read_text()


@pytest.mark.slow
def test_gradescope_output_has_the_documented_keys(clean_handout, tmp_path):
    import json
    folder = submission(clean_handout, tmp_path, "normalize_rows", "return v")
    run = subprocess.run([sys.executable, "-m", "engine", "grade", str(folder), "--format", "gradescope"],
                         capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert run.returncode == 0, run.stderr
    results = json.loads(run.stdout)
    assert set(results) >= {"score", "max_score", "tests", "output", "visibility"}
    assert results["max_score"] == 15.0 and 0 < results["score"] < 15
    for test in results["tests"]:
        assert set(test) >= {"name", "score", "max_score", "output"} and test["status"] in ("passed", "failed")
        assert isinstance(test["score"], float) and 0 <= test["score"] <= test["max_score"]
    assert results["score"] == sum(t["score"] for t in results["tests"])
    assert any("normals not renormalised" in t["output"] for t in results["tests"])


@pytest.mark.slow
def test_a_whole_class_is_graded_in_parallel_with_a_csv_and_a_report_each(clean_handout, tmp_path):
    import csv
    import zipfile
    room = tmp_path / "submissions"
    room.mkdir()
    signed = "# Name: {name}\n# Student number: {number}\n"

    def hand_in(name: str, body: str | None, function: str = "joint_term", number: str = "1000", flat: bool = False,
                zipped: bool = False, sign: bool = True):
        text = SOLUTION
        if body is not None:
            text = (submission(clean_handout, tmp_path / f"work_{name}", function, body)
                    / "engine/skinning/equation.py").read_text().split("\n", 2)[2]
        text = (signed.format(name=name, number=number) if sign else "# Name: " + name + "\n") + text
        where = "equation.py" if flat else "engine/skinning/equation.py"
        if zipped:
            with zipfile.ZipFile(room / f"{name}.zip", "w") as archive:
                archive.writestr(f"{name}/{where}", text)
            return
        (room / name / where).parent.mkdir(parents=True, exist_ok=True)
        (room / name / where).write_text(text)

    hand_in("correct", None, number="1001")
    hand_in("wrong", "both = np.zeros((7, 6), dtype=out.dtype)\nboth[:4, :3] = skin.T\nboth[4:, 3:] = normal_rotation.T\n"
            "np.matmul(weighted_rows * weighted_rows[:, 3:4], both, out=out)", number="1002", flat=True)
    hand_in("hanging", "while True:\n    pass", number="1003")
    hand_in("crashing", "import os\nos._exit(3)", function="skinning_matrix", number="1004")
    hand_in("zipped", None, number="1005", zipped=True)
    hand_in("unsigned", None, sign=False)
    from engine.course import confinement
    isolation = [] if confinement.unavailable() is None else ["--unsafe"]  # (a machine without bubblewrap)
    run = subprocess.run([sys.executable, "-m", "engine", "grade", str(room), "--class", "--jobs", "3", *isolation],
                         capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert run.returncode == 0, run.stderr
    assert "grading [####################] 6/6" in run.stderr
    with (room / "grades.csv").open() as table:
        rows = {r["submission"]: r for r in csv.DictReader(table)}
    assert set(rows) == {"correct", "wrong", "hanging", "crashing", "zipped.zip", "unsigned"}
    assert (rows["correct"]["score"], rows["correct"]["max"], rows["correct"]["number"]) == ("15", "15", "1001")
    assert rows["zipped.zip"]["score"] == "15" and rows["zipped.zip"]["student"] == "zipped"
    assert "weights applied twice" in rows["wrong"]["mistakes"] and rows["wrong"]["score"] != "15"
    assert "joint_term took more than 2.0 s of CPU time" in rows["hanging"]["mistakes"]
    assert "skinning_matrix ended the grader's process instead of returning (exit code 3)" in rows["crashing"]["mistakes"]
    assert rows["unsigned"]["number"] == "" and "add a comment at the top with your student number" in \
        rows["unsigned"]["mistakes"]
    for entry in rows:
        report = (room / "reports" / f"{entry}.txt").read_text()
        assert report.startswith(f"{entry}: ") and "score: " in report
