"""Last week's lab as a handout: forward kinematics from HTR. Its stubs fail, each usual mistake is
named, the project's own solution scores full marks; the lab list names both labs."""

from __future__ import annotations

import os
import subprocess
import sys
import types

import numpy as np
import pytest

from engine.animation import fk
from engine.cli import main
from engine.course import htr_grader
from engine.maths import euler_to_quat, quat_multiply
from tests.conftest import ROOT


@pytest.fixture(scope="module")
def handout(tmp_path_factory):
    out = tmp_path_factory.mktemp("htr") / "lab"
    assert main(["handout", "htr", "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def reference():
    return htr_grader.reference_data()


def test_the_labs_are_listed(capsys):
    assert main(["handout", "--list"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("skinning ") and "\nhtr " in out and "segment_trs, local_matrices, world_matrices" in out


@pytest.mark.slow
def test_the_stubs_fail_the_viewer_says_so_and_the_solution_gets_full_marks(handout, tmp_path):
    grade = subprocess.run([sys.executable, "-m", "engine", "grade", str(handout)], capture_output=True, text=True,
                           cwd=ROOT, timeout=600)
    assert grade.returncode == 1 and "score: 0/13 checks" in grade.stdout
    for piece in ("segment_trs", "local_matrices", "world_matrices"):
        assert f"not implemented yet: htr lab, engine/animation/fk.py {piece}:" in grade.stdout
    assert "waits for segment_trs" in grade.stdout
    env = {**os.environ, "PYTHONPATH": str(handout)}
    view = subprocess.run([sys.executable, "-m", "game", "view", "--headless", "--frames", "1"], capture_output=True,
                          text=True, cwd=handout, env=env, timeout=300)
    assert view.returncode == 1 and view.stderr.strip().startswith("error: not implemented yet: htr lab, "
                                                                    "engine/animation/fk.py")
    student = handout / "engine/animation/fk.py"
    original = student.read_text()
    try:
        student.write_text("# Name: Ada Student\n# Student number: 1234567\n" + (ROOT / "engine/animation/fk.py").read_text())
        grade = subprocess.run([sys.executable, "-m", "engine", "grade", str(handout)], capture_output=True, text=True,
                               cwd=ROOT, timeout=600)
        assert grade.returncode == 0 and "score: 13/13 checks" in grade.stdout, grade.stdout
        tests = subprocess.run([sys.executable, "-m", "pytest", "-q", "tests/test_lab_htr.py"], capture_output=True,
                               text=True, cwd=handout, env=env, timeout=300)
        assert tests.returncode == 0 and "13 passed" in tests.stdout, tests.stdout
    finally:
        student.write_text(original)


def frame_first(base, frames, order, degrees, to_cm):
    t, _, s = fk.segment_trs(base, frames, order, degrees, to_cm)
    q = quat_multiply(euler_to_quat(frames[..., 3:6], order, degrees), euler_to_quat(base[None, :, 3:6], order, degrees))
    return t, q, s


def rotated_translation(t, q, s):
    m = fk.local_matrices(np.zeros_like(t), q, s)
    m[..., :3, 3] = np.einsum("...ij,...j->...i", m[..., :3, :3], t)
    return m


def child_first(local, parents):
    world = np.empty_like(local)
    for j, p in enumerate(parents):
        world[j] = local[j] if p < 0 else local[j] @ world[p]
    return world


MISTAKES = {
    "translations are not in cm": dict(segment_trs=lambda b, f, order, degrees, to_cm: fk.segment_trs(
        b, f, order, degrees, 1.0)),
    "the base translation is missing": dict(segment_trs=lambda b, f, order, degrees, to_cm: (
        f[..., :3] * to_cm, *fk.segment_trs(b, f, order, degrees, to_cm)[1:])),
    "the rotations are multiplied the wrong way round": dict(segment_trs=frame_first),
    "the translation is rotated": dict(local_matrices=rotated_translation),
    "the rotation is transposed": dict(local_matrices=lambda t, q, s: fk.local_matrices(t, q * [-1, -1, -1, 1], s)),
    "the product is the wrong way round": dict(world_matrices=child_first),
    "the parents are left out": dict(world_matrices=lambda local, parents: np.array(local)),
}


@pytest.mark.parametrize("expected", list(MISTAKES))
def test_each_usual_mistake_is_named(reference, expected):
    functions = {n: getattr(fk, n) for n in ("segment_trs", "local_matrices", "world_matrices")}
    functions.update(MISTAKES[expected])
    student = types.SimpleNamespace(**functions)
    checks = [htr_grader.check_segment_trs(htr_grader._student(student), reference),
              htr_grader.check_local_matrices(htr_grader._student(student), reference),
              htr_grader.check_world_matrices(htr_grader._student(student), reference)]
    failed = [c for c in checks if not c.passed]
    assert len(failed) == 1 and expected in failed[0].message, [(c.piece, c.message) for c in failed]
