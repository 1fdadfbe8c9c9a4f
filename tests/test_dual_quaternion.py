"""Dual-quaternion skinning beside the lab's linear blend: no candy wrapper, volume kept, rigid cases exact,
every path the same, Maya's own weight-blended output matched."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from engine.authoring.twist import RADIUS, RINGS, tube
from engine.formats.obj import read_obj
from engine.formats.weights import JointWeights, SkinWeights, read_weights, write_weights
from engine.maths import compose, euler_to_quat
from engine.skinning import SkinnedGameObject
from engine.skinning import dual_quaternion as dq
from tests.conftest import ROOT, SHARED


def posed(character: SkinnedGameObject, method: str, path: str = "palette") -> np.ndarray:
    character.skinning_method, character.skinning_path = method, path
    return character.pose_mesh(frame=0).positions.astype(np.float64)


def volume(positions: np.ndarray, triangles: np.ndarray) -> float:
    p = positions[triangles]
    return float(np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6.0)


def test_a_180_degree_twist_collapses_the_linear_blend_but_not_the_dual_quaternion():
    character, rings = tube([0, 180, 0])
    for method, check in (("linear", "collapses"), ("dq", "keeps")):
        p = posed(character, method)
        radius = np.array([np.linalg.norm(p[rings == k][:, [0, 2]], axis=1).mean() for k in range(RINGS)])
        if check == "collapses":
            assert radius[RINGS // 2] < 0.1 * RADIUS, radius[RINGS // 2]
        else:
            assert np.abs(radius / RADIUS - 1).max() < 0.01, radius


def test_a_90_degree_bend_keeps_its_volume_with_dual_quaternions():
    character, _ = tube([0, 0, 90])
    rest = volume(character.bind_mesh.positions, character.bind_mesh.triangles)
    loss = {m: 1 - volume(posed(character, m), character.bind_mesh.triangles) / rest for m in ("linear", "dq")}
    assert abs(loss["dq"]) < 0.02 and loss["linear"] > abs(loss["dq"]), loss


def test_rigid_cases_are_the_same_for_both_methods():
    rng = np.random.default_rng(4)
    m = compose(rng.normal(0, 5, (3, 3)), euler_to_quat(rng.uniform(-180, 180, (3, 3)), "ZYX"), np.array([1.0, 1.7, 0.6]))
    p, n = rng.normal(0, 5, (50, 3)), rng.normal(size=(50, 3))
    for j in range(3):  # one influence
        one = np.full((50, 1), j)
        assert np.abs(dq.skin(p, n, one, np.ones((50, 1)), m)[0] - (p @ m[j, :3, :3].T + m[j, :3, 3])).max() < 1e-9
    same = np.repeat(m[:1], 3, axis=0)  # every joint moved by the same transform
    joints, weights = np.tile([0, 1, 2], (50, 1)), rng.dirichlet([1, 1, 1], 50)
    assert np.abs(dq.skin(p, n, joints, weights, same)[0] - (p @ m[0, :3, :3].T + m[0, :3, 3])).max() < 1e-9
    character, _ = tube([0, 0, 0])  # the character's paths, in float32, the whole tube turned and moved as one
    bind = character.data.bind_rows[:, :3].astype(np.float64)
    for path in ("tree", "palette"):
        out = {}
        for method in ("dq", "linear"):
            character.skinning_method, character.skinning_path = method, path
            character.animator.apply_pose()
            character.joints[0].rotation = euler_to_quat(np.array([70.0, -40.0, 25.0]), "ZYX")
            character.joints[0].position = (12.0, -4.0, 30.0)
            character.draw()
            out[method] = character.vertices[:, :3].astype(np.float64)
        assert np.abs(out["linear"] - bind).max() > 10.0  # far from the rest pose, where the two agree by definition
        assert np.abs(out["dq"] - out["linear"]).max() < 1e-3, path


def test_a_scaled_joint_goes_through_phase_one_on_the_tree_and_palette_paths():
    character, _ = tube([0, 60, 40])
    rows = character.data.bind_rows.astype(np.float64)
    for path in ("tree", "palette"):
        character.skinning_method, character.skinning_path = "dq", path
        character.animator.apply_pose()
        character.joints[1].scale = (1.0, 1.6, 0.7)  # non-uniform: the scale/shear matrices are not the identity
        character.draw()
        assert not character.pose.dq_rigid
        reference = dq.skin(rows[:, :3], rows[:, 3:6], character.data.joints, character.data.weights.astype(np.float64),
                            character.computed_pose().palette())
        assert np.abs(character.vertices[:, :3] - reference[0]).max() < 1e-4, path
        assert np.abs(character.vertices[:, 3:6] - reference[1]).max() < 1e-4, path
    character.joints[1].scale = (1.0, 1.0, 1.0)
    character.draw()
    assert character.pose.dq_rigid  # no joint scales: the kernels skip phase 1


def test_the_tree_and_palette_paths_agree_for_dual_quaternions_and_the_blend():
    from engine.skinning.sample import load_sample
    for method in ("dq", "blend"):
        results = []
        for path in ("tree", "palette"):
            guy = load_sample()
            guy.data.blend[:] = np.linspace(0, 1, len(guy.data.blend))  # a blend that varies over the mesh
            guy.animator.set_clip(3)
            results.append(posed_frame(guy, method, path))
        assert np.abs(results[0] - results[1]).max() < 1e-3
        reference = dq_reference(guy, 12)
        if method == "dq":
            assert np.abs(results[1][:, :3] - reference).max() < 1e-3


def test_a_v_line_no_face_uses_is_skinned_without_nan_on_every_path():
    from engine.animation.clip import AnimationClip, Skeleton
    from tests.conftest import two_joint_rig
    frames = np.zeros((2, 2, 7))
    frames[..., 6] = 1
    frames[1, 1, 5] = 70.0  # Upper bent about z
    mesh, weights, htr = two_joint_rig(frames)
    mesh.positions = np.vstack([mesh.positions, [[1.0, 15.0, 0.0]]])  # an extra v line: no face, no normal
    weights.points = mesh.positions.copy()
    weights.joints[1].indices = np.append(weights.joints[1].indices, len(mesh.positions) - 1)
    weights.joints[1].weights = np.append(weights.joints[1].weights, 1.0)
    for method in ("linear", "dq", "blend"):
        for path in ("tree", "palette"):
            root = SkinnedGameObject.from_data(mesh.copy(), weights, Skeleton.from_htr(htr),
                                               [AnimationClip.from_htr(htr, "t")])
            root.skinning_method, root.skinning_path = method, path
            posed = root.pose_mesh(frame=1)
            assert np.isfinite(root.vertices).all(), (method, path)
            assert np.isfinite(posed.positions).all() and not np.allclose(posed.positions[-1], [1.0, 15.0, 0.0])


def test_the_lab_functions_pose_the_tree_as_the_engine_does_for_every_method():
    from engine.skinning.sample import load_sample
    for method in ("linear", "dq", "blend"):
        results = []
        for lab in (False, True):  # True: a handout's tree walk, the lab's functions one joint at a time
            guy = load_sample()
            guy.data.blend[:] = np.linspace(0, 1, len(guy.data.blend))
            guy.animator.set_clip(3)
            guy.lab_functions = lab
            results.append(posed_frame(guy, method, "tree"))
        assert np.abs(results[0] - results[1]).max() < 1e-3, method


def posed_frame(guy, method, path, frame=12):
    guy.skinning_method, guy.skinning_path = method, path
    guy.animator.seek(frame)
    guy.draw()
    return guy.vertices[:, :6].astype(np.float64).copy()


def dq_reference(guy, frame) -> np.ndarray:
    guy.animator.seek(frame)
    rows = guy.data.bind_rows.astype(np.float64)
    return dq.skin(rows[:, :3], rows[:, 3:6], guy.data.joints, guy.data.weights.astype(np.float64),
                   guy.computed_pose().palette())[0]


@pytest.mark.slow
@pytest.mark.render
def test_the_gpu_draws_what_the_cpu_paths_draw_with_dual_quaternions(tmp_path):
    shots = {}
    for name, extra in (("tree", []), ("gpu", ["--gpu"])):
        out = tmp_path / f"{name}.png"
        run = subprocess.run([sys.executable, "-m", "game", "view", "--headless", "--skinning", "dq", "--clip", "jab",
                              "--frames", "20", "--size", "240x240", "--screenshot", str(out), *extra],
                             capture_output=True, text=True, cwd=ROOT, timeout=300)
        assert run.returncode == 0, run.stderr
        shots[name] = np.asarray(Image.open(out).convert("RGB")).astype(int)
    assert (np.abs(shots["tree"] - shots["gpu"]).sum(axis=2) > 30).mean() < 0.002


def test_blend_weights_travel_in_the_weights_file(tmp_path):
    character, _ = tube([0, 90, 0])
    weights = SkinWeights([JointWeights("Lower", np.arange(3), np.ones(3))], points=np.zeros((3, 3)))
    weights.blend = np.array([0.0, 0.25, 1.0])
    write_weights(weights, tmp_path / "w.xml")
    again = read_weights(tmp_path / "w.xml")
    assert again.joint_names == ["Lower"] and again.blend == pytest.approx([0.0, 0.25, 1.0])
    assert 'source="blendWeights"' in (tmp_path / "w.xml").read_text()


DQ_FILE = SHARED / "fbx" / "maya_dq_weights_7500_binary.fbx"


@pytest.mark.skipif(not DQ_FILE.exists(), reason="no ../shared/fbx (third-party files; set SKINNING_SHARED)")
@pytest.mark.parametrize("reference, frame", [("maya_dq_weights_10", 9), ("maya_dq_weights_18", 17)])
def test_mayas_weight_blended_skinning_is_matched_and_linear_blend_is_not(tmp_path, reference, frame, capsys):
    from engine.cli import main
    from engine.convert.fbx_scene import load_fbx
    out = tmp_path / "out"
    assert main(["convert", str(DQ_FILE), "--out", str(out), "--fps", "24"]) == 0  # its stack starts at 1/24 s
    stem = DQ_FILE.stem
    conversion = load_fbx(DQ_FILE, 24).conversion
    expected = read_obj(DQ_FILE.parent / f"{reference}.obj", load_materials=False).positions
    expected = (expected @ conversion[:3, :3].T + conversion[:3, 3]) * 100.0
    height = float(np.ptp(expected, axis=0).max())
    errors = {}
    for method in ("blend", "linear"):
        posed_obj = tmp_path / f"{method}.obj"
        assert main(["pose", "--obj", str(out / f"{stem}.obj"), "--weights", str(out / f"{stem}_weights.xml"),
                     "--htr", str(out / f"{stem}_Take_001.htr"), "--frame", str(frame), "--out", str(posed_obj),
                     "--method", method]) == 0
        errors[method] = float(np.abs(read_obj(posed_obj, load_materials=False).positions - expected).max()) / height
    print(f"{reference}: weight-blended error {errors['blend']:.2e}, linear blend {errors['linear']:.2e} of the height")
    assert errors["blend"] < 1e-4 and errors["linear"] > 1e-2, errors


if __name__ == "__main__":  # the figures docs/students.md quotes: python -m tests.test_dual_quaternion
    twisted, rings = tube([0, 180, 0])
    for method in ("dq", "linear"):
        p = posed(twisted, method)
        radius = np.array([np.linalg.norm(p[rings == k][:, [0, 2]], axis=1).mean() for k in range(RINGS)])
        print(f"twisted 180°, {method:>6}: largest change of a ring's radius {np.abs(radius / RADIUS - 1).max():.1e} "
              f"of the radius; the middle ring's radius {radius[RINGS // 2] / RADIUS:.3f} of the rest")
    bent, _ = tube([0, 0, 90])
    rest = volume(bent.bind_mesh.positions, bent.bind_mesh.triangles)
    for method in ("dq", "linear"):
        loss = 1 - volume(posed(bent, method), bent.bind_mesh.triangles) / rest
        print(f"bent 90°, {method:>6}: volume lost {loss:.2%}")
