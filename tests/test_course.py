"""The course kit: the skinning lab's handout is built from the project, installs, runs with its stubs, and its
grader names the usual mistakes; the project's own solution gets full marks."""

from __future__ import annotations

import os
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest

from engine.cli import main
from engine.course import skinning_grader
from engine.course.handout import stubbed
from engine.course.labs import SKINNING
from engine.skinning import equation
from tests.conftest import ROOT


@pytest.fixture(scope="module")
def handout(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("handout") / "lab"
    assert main(["handout", "skinning", "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def reference(handout) -> dict:
    return skinning_grader.load_reference(handout / "tests" / "lab_reference.npz")


def in_handout(handout: Path, *command: str, timeout: float = 300) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(handout)}
    return subprocess.run([sys.executable, *command], cwd=handout, env=env, capture_output=True, text=True,
                          timeout=timeout)


def test_the_handout_has_the_files_the_stubs_and_the_project_keeps_its_solution(handout):
    for name in ("pyproject.toml", "README.md", "tests/test_lab_skinning.py", "tests/lab_reference.npz",
                 "engine/skinning/equation.py", "game/app.py", "shaders/mesh.vert", "assets/guy.obj"):
        assert (handout / name).exists(), name
    student = (handout / "engine/skinning/equation.py").read_text()
    assert student.count("raise NotImplementedError(") == len(SKINNING.pieces) and "# lab-solution: begin" not in student
    assert "v'_i = sum_j  w_ji · T_j^W · (T_j^Bind)^-1 · v_i" in (handout / "README.md").read_text()
    assert "HANDOUT = True" in (handout / "engine/course/settings.py").read_text()
    assert "HANDOUT = False" in (ROOT / "engine/course/settings.py").read_text()
    assert not (handout / "tests" / "test_gltf.py").exists()  # the project's own tests stay home


def test_a_region_without_its_end_is_refused():
    from engine.errors import EngineError
    with pytest.raises(EngineError, match="has no '# lab-solution: end'"):
        stubbed("def f():\n    # lab-solution: begin skinning/joint_term\n    return 1\n", SKINNING, "x.py")


@pytest.mark.slow
def test_the_handouts_own_readme_commands_install_and_test_in_a_fresh_venv(tmp_path):
    """The README's install line run as written, in a venv with nothing in it; its test step then runs the checks:
    every stub fails, and with the project's solution in place every check passes."""
    from engine.cli import main
    lab = tmp_path / "lab"
    assert main(["handout", "skinning", "--out", str(lab)]) == 0
    readme = (lab / "README.md").read_text()
    install = next(line.strip() for line in readme.splitlines() if "pip install" in line)
    assert install.startswith("python3 -m venv .venv") and "'.[test]'" in install
    assert "python -m pytest -q" in readme
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["PATH"] = os.pathsep.join(p for p in env["PATH"].split(os.pathsep) if ".venv" not in p)

    def in_venv(command: str) -> subprocess.CompletedProcess:
        return subprocess.run(["bash", "-c", f". .venv/bin/activate && {command}"], cwd=lab, env=env,
                              capture_output=True, text=True, timeout=900)
    run = subprocess.run(["bash", "-c", install.replace("python3 ", f"{sys.executable} ", 1)], cwd=lab, env=env,
                         capture_output=True, text=True, timeout=900)
    assert run.returncode == 0, run.stderr[-2000:]
    where = in_venv("cd / && python -c 'import engine.course.settings as s, engine, sys; print(s.HANDOUT, "
                    "engine.__file__, sys.prefix)'")
    flag, module, prefix = where.stdout.split()
    assert flag == "True" and Path(module).is_relative_to(lab) and Path(prefix) == lab / ".venv"
    stubs = in_venv("python -m pytest -q")
    count = len(SKINNING.pieces) + len(skinning_grader.reference_data()["character_frames"])
    assert stubs.returncode == 1 and f"{count} failed" in stubs.stdout, stubs.stdout[-2000:]
    (lab / "engine/skinning/equation.py").write_text((ROOT / "engine/skinning/equation.py").read_text())
    solved = in_venv("python -m pytest -q")
    assert solved.returncode == 0 and f"{count} passed" in solved.stdout, solved.stdout[-2000:]


@pytest.mark.slow
def test_the_grader_fails_every_stub_with_not_implemented(handout, capsys):
    assert main(["grade", str(handout)]) == 1
    out = capsys.readouterr().out
    for piece in SKINNING.pieces:
        assert f"not implemented yet: skinning lab, engine/skinning/equation.py {piece}:" in out
    assert "score: 0/" in out and "add a comment at the top with your name and student number" in out


def solution(**wrong) -> types.SimpleNamespace:
    """The project's functions, with some replaced by the given wrong ones."""
    functions = {name: getattr(equation, name) for name in SKINNING.pieces}
    functions.update(wrong)
    return types.SimpleNamespace(**functions)


def _normals_without_scale_removed(skin):
    a = np.asarray(skin)[:3, :3]
    return np.linalg.inv(a).T * np.linalg.det(a)


def _joint_term(positions, normals):
    """A wrong joint_term from two formulas ``(M, N, rows) -> (n,3)``."""
    def term(skin, normal_rotation, rows, out):
        out[:, :3] = positions(skin, normal_rotation, rows)
        out[:, 3:] = normals(skin, normal_rotation, rows)
    return term


def _assigned_not_added(terms, index, count):
    out = np.zeros((int(count), 6))
    out[index] = terms
    return out


def _first_term_only(terms, index, count):
    out = np.zeros((int(count), 6))
    seen = set()
    for k, i in enumerate(index):
        if int(i) not in seen:
            seen.add(int(i))
            out[i] = terms[k]
    return out


def _averaged(terms, index, count):
    out = np.zeros((int(count), 6))
    np.add.at(out, index, terms)
    return out / np.maximum(np.bincount(index, minlength=int(count)), 1)[:, None]


def good_positions(m, n, r):
    return r[:, :4] @ m.T


def good_normals(m, n, r):
    return r[:, 4:] @ n.T


MISTAKES = {
    "the bind matrix is not inverted": dict(skinning_matrix=lambda w, b: w @ b),
    "the multiplication is in the wrong order": dict(skinning_matrix=lambda w, b: np.linalg.inv(b) @ w),
    "weights ignored": dict(joint_term=_joint_term(lambda m, n, r: (r[:, :3] / r[:, 3:4]) @ m[:, :3].T + m[:, 3],
                                                   lambda m, n, r: (r[:, 4:] / r[:, 3:4]) @ n.T)),
    "weights applied twice": dict(joint_term=_joint_term(lambda m, n, r: r[:, 3:4] * (r[:, :4] @ m.T),
                                                         lambda m, n, r: r[:, 3:4] * (r[:, 4:] @ n.T))),
    "the translation is not weighted": dict(joint_term=_joint_term(lambda m, n, r: r[:, :3] @ m[:, :3].T + m[:, 3],
                                                                   good_normals)),
    "translation applied to normals": dict(joint_term=_joint_term(good_positions,
                                                                  lambda m, n, r: r[:, 4:] @ n.T + r[:, 3:4] * m[:, 3])),
    "scale left in normals: use the normal rotation N": dict(joint_term=_joint_term(good_positions,
                                                                                    lambda m, n, r: r[:, 4:] @ m[:, :3].T)),
    "scale left in normals: the 3x3 part as it is": dict(normal_matrix=lambda s: np.asarray(s)[..., :3, :3]),
    "scale left in normals: the inverse-transpose still scales them": dict(normal_matrix=_normals_without_scale_removed),
    "translation applied to normals: return the 3x3 rotation only": dict(normal_matrix=lambda s: np.asarray(s)),
    "normals not renormalised": dict(normalize_rows=lambda v, out=None: v),
    "weights not summed: out[vertex_of_term] = terms keeps one joint's term": dict(sum_terms=_assigned_not_added),
    "weights not summed: each vertex kept its first joint's term only": dict(sum_terms=_first_term_only),
    "the terms are averaged, not summed": dict(sum_terms=_averaged),
    "the 3x4 skinning matrix on (w n, w) adds w t": dict(joint_term=_joint_term(
        good_positions, lambda m, n, r: r[:, 4:] @ m[:, :3].T + r[:, 3:4] * m[:, 3])),
    "translation applied to normals (unweighted)": dict(joint_term=_joint_term(
        good_positions, lambda m, n, r: r[:, 4:] @ n.T + m[:, 3])),
    "the matrices are transposed (row-vector convention)": dict(joint_term=_joint_term(
        lambda m, n, r: r[:, :3] @ m[:, :3] + r[:, 3:4] * m[:, 3], lambda m, n, r: r[:, 4:] @ n)),
    "the matrix is transposed (row-vector convention)": dict(skinning_matrix=lambda w, b: (w @ np.linalg.inv(b)).T),
    "the normal rotation is transposed (row-vector convention)": dict(
        normal_matrix=lambda s: np.swapaxes(equation.normal_matrix(np.asarray(s)), -1, -2)),
}


@pytest.mark.parametrize("expected", list(MISTAKES))
def test_each_usual_mistake_gets_the_message_that_names_it(reference, expected):
    student = solution(**MISTAKES[expected])
    checks = [skinning_grader.check_skinning_matrix(student, reference), skinning_grader.check_normal_matrix(student, reference),
              skinning_grader.check_joint_term(student, reference), skinning_grader.check_sum_terms(student, reference),
              skinning_grader.check_normalize_rows(student, reference)]
    failed = [c for c in checks if not c.passed]
    assert len(failed) == 1 and expected in failed[0].message, [(c.piece, c.message) for c in failed]


@pytest.mark.slow
def test_the_projects_own_solution_gets_full_marks_and_the_demo_runs_before_and_after(handout, tmp_path):
    before = in_handout(handout, "-m", "game", "view", "--headless", "--frames", "2", "--size", "160x160",
                        "--screenshot", str(tmp_path / "before.png"), "--gpu")
    assert before.returncode == 0, before.stderr
    assert "skinning not implemented yet, drawn in the bind pose" in before.stderr
    assert "the tree path (--palette and --gpu are off)" in before.stderr
    student = handout / "engine/skinning/equation.py"
    original = student.read_text()
    try:
        signed = "# Name: Ada Student\n# Student number: 1234567\n"
        student.write_text(signed + (ROOT / "engine/skinning/equation.py").read_text())
        grade = subprocess.run([sys.executable, "-m", "engine", "grade", str(handout)], capture_output=True, text=True,
                               cwd=ROOT, timeout=600)
        assert grade.returncode == 0, grade.stdout + grade.stderr
        assert "score: 15/15 checks" in grade.stdout and "submission rules, engine/skinning/equation.py: ok" in grade.stdout
        pytest_run = in_handout(handout, "-m", "pytest", "-q", "tests/test_lab_skinning.py")
        assert pytest_run.returncode == 0 and "15 passed" in pytest_run.stdout, pytest_run.stdout
        after = in_handout(handout, "-m", "game", "view", "--headless", "--frames", "10", "--clip", "wave", "--size",
                           "160x160", "--screenshot", str(tmp_path / "after.png"))
        assert after.returncode == 0 and "not implemented" not in after.stderr, after.stderr
        from PIL import Image
        a, b = (np.asarray(Image.open(tmp_path / f).convert("RGB")).astype(int) for f in ("before.png", "after.png"))
        assert (np.abs(a - b).sum(axis=2) > 60).mean() > 0.005  # posed now, not the bind pose
    finally:
        student.write_text(original)
