"""The per-frame core (issue: per-frame cost): batched pose, compiled kernels against the numpy reference,
shared bind data, hand-moved joints, the GLB writer and the benchmark's commands."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

from engine.animation import AnimationClip, Skeleton
from engine.animation.clip import world_from_local
from engine.animation.pose import Pose
from engine.maths import compose, euler_to_quat, quat_to_matrix
from engine.scene import GameObject
from engine.skinning import SkinnedGameObject, skinning_matrices
from engine.skinning.equation import normal_matrix
from engine.skinning.kernels import _linear_blend, blend_runs, linear_blend_serial, run_blend_parallel, run_blend_serial
from engine.skinning.sample import load_sample
from tests.conftest import ROOT, two_joint_rig


def random_skeleton(rng, joints=9) -> Skeleton:
    parents = np.array([-1] + [int(rng.integers(0, j)) for j in range(1, joints)])
    local = compose(rng.normal(0, 5, (joints, 3)), euler_to_quat(rng.uniform(-60, 60, (joints, 3))),
                    rng.uniform(0.5, 1.5, (joints, 3)))
    return Skeleton([f"j{i}" for i in range(joints)], parents, local)


def test_world_matrices_level_by_level_equal_the_joint_by_joint_product():
    rng = np.random.default_rng(1)
    skeleton = random_skeleton(rng, 15)
    expected = np.empty_like(skeleton.bind_local)
    for j, p in enumerate(skeleton.parents):
        expected[j] = skeleton.bind_local[j] if p < 0 else expected[p] @ skeleton.bind_local[j]
    np.testing.assert_allclose(world_from_local(skeleton.bind_local, skeleton.parents), expected, atol=1e-12)


@pytest.mark.parametrize("scaled", ["joints scaled anyhow", "joints as scaled as in the bind pose"])
def test_the_pose_kernel_equals_the_numpy_reference(scaled):
    """Both ways the normal rows' det^(2/3) is taken: a cube root of each joint's own, and, for joints within 1% of
    the root's, a series about the root's (the root is scaled 1.5 here)."""
    rng = np.random.default_rng(2)
    skeleton = random_skeleton(rng)
    pose = Pose(skeleton)
    n = len(skeleton)
    pose.translations[:] = rng.normal(0, 10, (n, 3))
    pose.rotations[:] = euler_to_quat(rng.uniform(-90, 90, (n, 3)))
    if scaled == "joints scaled anyhow":
        pose.scales[:] = rng.uniform(0.5, 2.0, (n, 3))
    else:  # the bind pose's stretch, within 0.02% per axis: every skinning matrix's det within 1% of the root's
        pose.scales[:] *= rng.uniform(0.9998, 1.0002, (n, 3))
    root = compose([3.0, -1.0, 2.0], euler_to_quat([10, 70, -20]), 1.5)
    pose.compute(root)
    local = compose(pose.translations, pose.rotations, pose.scales)
    world = world_from_local(local, skeleton.parents, root)
    skin = skinning_matrices(world, skeleton.inverse_bind)  # T_j^W · (T_j^Bind)^-1
    np.testing.assert_allclose(pose.local, local, atol=1e-12)
    np.testing.assert_allclose(pose.world, world, atol=1e-10)
    np.testing.assert_allclose(pose.skin[:n].reshape(-1, 3, 4), skin[:, :3], rtol=1e-5, atol=1e-4)
    np.testing.assert_allclose(pose.normal[:n].reshape(-1, 3, 4)[..., :3], normal_matrix(skin), rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(pose.skin[n].reshape(3, 4), root[:3], atol=1e-6)  # the root's slot


def test_sampling_and_crossfading_equal_the_numpy_slerp():
    rng = np.random.default_rng(3)
    skeleton = random_skeleton(rng, 6)
    frames, n = 5, len(skeleton)
    clip = AnimationClip("c", 30.0, rng.normal(0, 3, (frames, n, 3)), euler_to_quat(rng.uniform(-170, 170, (frames, n, 3))),
                         rng.uniform(0.8, 1.2, (frames, n)), skeleton.names)
    pose, other = Pose(skeleton), Pose(skeleton)
    for position in (0.0, 1.25, 3.5, 4.75):  # 4.75 wraps from the last frame to the first
        pose.sample(clip, position)
        t, q, s = clip.sample(position)
        np.testing.assert_allclose(pose.translations, t, atol=1e-12)
        np.testing.assert_allclose(quat_to_matrix(pose.rotations), quat_to_matrix(q), atol=1e-9)
        np.testing.assert_allclose(pose.scales, np.repeat(s[:, None], 3, 1), atol=1e-12)
    other.sample(clip, 1.0)
    pose.sample(clip, 3.0)
    pose.blend_from(other, 0.25)  # 25% of the way from frame 1 to frame 3
    from engine.maths import slerp
    expected = slerp(clip.rotations[1], clip.rotations[3], 0.25)
    np.testing.assert_allclose(quat_to_matrix(pose.rotations), quat_to_matrix(expected), atol=1e-9)
    np.testing.assert_allclose(pose.translations, 0.75 * clip.translations[1] + 0.25 * clip.translations[3], atol=1e-12)


@pytest.fixture
def guy():
    """A fresh sample character for each test: the tests change its clip and its path."""
    return load_sample()


def test_palette_kernel_equals_the_lab_tree_path_on_every_clip(guy):
    height = np.ptp(guy.bind_mesh.positions, axis=0).max()
    for index, clip in enumerate(guy.clips):
        guy.animator.set_clip(index)
        for frame in range(0, clip.num_frames, 7):
            guy.skinning_path = "tree"
            guy.pose_mesh(seconds=(frame + 0.4) / clip.fps)
            tree = guy.vertices.copy()
            guy.skinning_path = "palette"
            guy.draw()
            np.testing.assert_allclose(guy.vertices[:, :3], tree[:, :3], atol=1e-5 * height)
            np.testing.assert_allclose(guy.vertices[:, 3:6], tree[:, 3:6], atol=1e-5)
            np.testing.assert_array_equal(guy.vertices[:, 6:], tree[:, 6:])  # uv untouched


@pytest.mark.slow
def test_the_compiled_blend_is_its_python_source_compiled(guy):
    guy.animator.set_clip(1)
    guy.pose_mesh(frame=5)
    pose, data = guy.computed_pose(), guy.data
    outs = [guy.vertices.copy() for _ in range(4)]
    for kernel, out in zip((_linear_blend, linear_blend_serial), outs[:2], strict=True):
        kernel(pose.skin, pose.normal, data.joints, data.weights, data.bind_rows, out)
    layout = data.blend_runs
    for kernel, out in zip((run_blend_serial, run_blend_parallel), outs[2:], strict=True):
        kernel(pose.skin, pose.normal, layout.runs, layout.joints, layout.weights, data.bind_columns, out)
    np.testing.assert_allclose(outs[1], outs[0], atol=1e-4)
    np.testing.assert_allclose(outs[2], outs[1], atol=1e-4)  # the run order: sum_j w (M v) for (sum_j w M) v
    np.testing.assert_array_equal(outs[3], outs[2])  # the runs spread across cores give what one core gives
    np.testing.assert_array_equal(outs[2][:, 6:], guy.vertices[:, 6:])  # uv untouched


def test_blend_runs_cover_every_vertex_once_with_its_own_weights():
    joints = np.array([[0, 0, 0], [0, 0, 0], [2, 1, 0], [1, 2, 0], [1, 0, 0], [3, 0, 0]], np.int32)
    weights = np.array([[1, 0, 0], [1, 0, 0], [0.75, 0.25, 0], [0.5, 0.5, 0], [1, 0, 0], [1, 0, 0]], np.float32)
    layout = blend_runs(joints, weights, run_length=2)
    assert layout.runs.tolist() == [[0, 2, 0, 1], [2, 4, 1, 2], [4, 5, 3, 1], [5, 6, 4, 1]]
    assert layout.joints.tolist() == [0, 1, 2, 1, 3]
    np.testing.assert_array_equal(layout.weights[:, 2:4], [[0.25, 0.5], [0.75, 0.5], [0, 0]])  # joint 1, then 2
    bare = blend_runs(np.zeros((2, 1), np.int32), np.zeros((2, 1), np.float32))  # no weight at all: the origin
    out = np.full((2, 8), 7.0, np.float32)
    skin = np.tile(np.eye(4, dtype=np.float32)[:3].ravel(), (1, 1))
    run_blend_serial(skin, skin, bare.runs, bare.joints, bare.weights, np.ones((6, 2), np.float32), out)
    np.testing.assert_array_equal(out[:, :6], 0.0)


def test_instances_share_bind_data_and_keep_their_own_pose_and_vertices(guy):
    a, b = SkinnedGameObject.instance(guy.data, "a"), SkinnedGameObject.instance(guy.data, "b")
    assert a.data is b.data and a.bind_mesh is b.bind_mesh
    assert a.vertices is not b.vertices and a.pose is not b.pose
    a.animator.set_clip(1)
    b.animator.set_clip(2)
    b.position = (100.0, 0.0, 0.0)
    for path in ("tree", "palette"):
        a.skinning_path = b.skinning_path = path
        a.update(0.3)
        b.update(0.3)
        a.draw()
        b.draw()
        assert not np.allclose(a.vertices[:, :3], b.vertices[:, :3])
    a_alone = SkinnedGameObject.instance(guy.data)  # the same clip and time without b beside it
    a_alone.animator.set_clip(1)
    a_alone.skinning_path = "palette"
    a_alone.update(0.6)
    a_alone.draw()
    np.testing.assert_allclose(a_alone.vertices, a.vertices, atol=1e-5)


def test_a_joint_moved_by_hand_moves_its_children_and_its_skin():
    mesh, weights, htr = two_joint_rig()
    root = SkinnedGameObject.from_data(mesh, weights, Skeleton.from_htr(htr), [AnimationClip.from_htr(htr)])
    lower, upper = root.joints
    before = upper.world_matrix.copy()
    lower.rotation = euler_to_quat([0, 0, 90])  # as a script or an IK component would
    turn = quat_to_matrix(euler_to_quat([0, 0, 90]))
    np.testing.assert_allclose(upper.world_matrix[:3, 3], turn @ before[:3, 3], atol=1e-9)
    np.testing.assert_allclose(lower.local_matrix[:3, :3], turn, atol=1e-12)
    for path in ("tree", "palette"):
        root.skinning_path = path
        root.draw()
        np.testing.assert_allclose(root.skinned_mesh.positions, mesh.positions @ turn.T, atol=1e-5)
    upper.position = upper.position + [0.0, 5.0, 0.0]
    np.testing.assert_allclose(upper.world_matrix[:3, 3], turn @ (before[:3, 3] + [0, 5, 0]), atol=1e-9)


def test_an_object_attached_to_a_joint_follows_the_pose_and_the_root():
    frames = np.zeros((2, 2, 7))
    frames[..., 6] = 1
    frames[0, 1, 5] = 90  # segment 0 (Lower) turns about z at frame 1
    mesh, weights, htr = two_joint_rig(frames)
    root = SkinnedGameObject.from_data(mesh, weights, Skeleton.from_htr(htr), [AnimationClip.from_htr(htr)])
    sword = root.find("Upper").add_child(GameObject("sword", position=(0.0, 3.0, 0.0)))
    np.testing.assert_allclose(sword.world_position, [0, 13, 0], atol=1e-9)
    root.pose_mesh(frame=1)
    np.testing.assert_allclose(sword.world_position, [-13, 0, 0], atol=1e-9)
    root.position = (0.0, 0.0, 4.0)
    np.testing.assert_allclose(sword.world_position, [-13, 0, 4], atol=1e-9)


def test_float32_meets_the_agreement_of_a_float64_evaluation(guy):
    guy.animator.set_clip(3)
    guy.skinning_path = "palette"
    guy.pose_mesh(frame=30)
    world = guy.joint_world_matrices()
    skin = np.concatenate([skinning_matrices(world, guy.skeleton.inverse_bind), guy.world_matrix[None]])
    data = guy.data
    p = data.vertices[:, :3].astype(np.float64)
    blended = np.einsum("gk,gkrc->grc", data.weights.astype(np.float64), skin[data.joints][:, :, :3])
    expected = np.einsum("grc,gc->gr", blended[:, :, :3], p) + blended[:, :, 3]
    height = np.ptp(guy.bind_mesh.positions, axis=0).max()
    assert np.abs(guy.vertices[:, :3] - expected).max() < 1e-6 * height


def test_the_gpu_path_needs_no_cpu_skinning_and_keeps_its_palette_current(guy):
    c = SkinnedGameObject.instance(guy.data)
    c.skinning_path = "gpu"
    handed = []
    c.mesh_listeners.append(handed.append)
    c.update(0.1)
    c.draw()
    assert handed == []
    np.testing.assert_allclose(c.gpu_palette[:-1], c.joint_world_matrices() @ c.skeleton.inverse_bind, atol=1e-4)


# -- the GLB writer -----------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def guy_glb(tmp_path_factory):
    out = tmp_path_factory.mktemp("glb") / "guy.glb"
    from engine.cli import main
    assert main(["export", "sample", "--gltf", str(out)]) == 0
    return out


def test_export_round_trips_through_the_converter(guy, guy_glb):
    from engine.convert.gltf import load_gltf_character
    back = load_gltf_character(guy_glb)
    assert [c.name for c in back.clips] == [c.name for c in guy.clips]
    height = np.ptp(guy.bind_mesh.positions, axis=0).max()
    for index, clip in enumerate(guy.clips):
        guy.animator.set_clip(index)
        back.animator.set_clip(index)
        for frame in range(0, clip.num_frames, 3):
            guy.pose_mesh(frame=frame)
            posed = back.pose_mesh(frame=frame).positions  # the GLB's vertices are the sample's GPU vertices
            assert np.abs(posed - guy.vertices[: guy.data.drawn, :3]).max() < 1e-4 * height


def test_export_writes_the_benchmark_grid_and_refuses_a_bad_size(tmp_path, capsys):
    from engine.cli import main
    from engine.convert.gltf import load_gltf_character
    assert main(["export", "grid:1000", "--gltf", str(tmp_path / "grid.glb")]) == 0
    grid = load_gltf_character(tmp_path / "grid.glb")
    assert grid.data.drawn == 1000 and grid.data.joints.shape[1] == 4
    for bad in ("grid:ten", "grid:3"):
        assert main(["export", bad, "--gltf", str(tmp_path / "x.glb")]) == 1
        assert "expected grid:N" in capsys.readouterr().err
    assert not (tmp_path / "x.glb").exists()


def test_export_of_lab_files_by_their_obj(tmp_path):
    from engine.cli import main
    from engine.formats import write_htr, write_obj, write_weights
    mesh, weights, htr = two_joint_rig()
    write_obj(mesh, tmp_path / "bar.obj")
    write_weights(weights, tmp_path / "bar_weights.xml")
    write_htr(htr, tmp_path / "bar_bend.htr")
    assert main(["export", str(tmp_path / "bar.obj"), "--gltf", str(tmp_path / "bar.glb")]) == 0
    assert (tmp_path / "bar.glb").read_bytes()[:4] == b"glTF"
    assert main(["export", str(tmp_path / "none.obj"), "--gltf", str(tmp_path / "x.glb")]) == 1
    assert not (tmp_path / "x.glb").exists()


def raylib_command(*args):
    try:
        import pyray  # noqa: F401
    except ImportError:
        pytest.fail("raylib (pyray) is not installed, though .[test] installs it: pip install -e '.[test]'")
    command = [sys.executable, "-m", "engine.cli.raylib_peer", *args]
    if not os.environ.get("DISPLAY"):
        if shutil.which("xvfb-run") is None:
            pytest.skip("no display and no xvfb-run for raylib's window")
        command = ["xvfb-run", "-a", *command]
    return command


def test_raylib_loads_the_exported_file_and_plays_it_as_the_engine_does(guy, guy_glb, tmp_path):
    dump = tmp_path / "raylib.npy"
    run = subprocess.run(raylib_command(str(guy_glb), "--clip", "1", "--frames", "5", "--dump", "8", str(dump)),
                         capture_output=True, text=True, timeout=300, env={**os.environ, "XDG_RUNTIME_DIR": "/tmp"})
    assert run.returncode == 0, run.stderr
    result = json.loads(run.stdout.strip().splitlines()[-1])
    assert result["vertices"] == guy.data.drawn and result["bones"] == len(guy.joints) + 1
    guy.animator.set_clip(1)
    guy.pose_mesh(seconds=8 / 60)  # raylib samples glTF animations at 60 keyframes per second
    height = np.ptp(guy.bind_mesh.positions, axis=0).max()
    raylib_cm = np.load(dump) * 100.0
    assert np.abs(raylib_cm - guy.vertices[: guy.data.drawn, :3]).max() < 1e-4 * height


# -- the benchmark's commands -----------------------------------------------------------------------

def bench(*args):
    run = subprocess.run([sys.executable, "-m", "engine", "bench", *args], capture_output=True, text=True, cwd=ROOT,
                         timeout=600, env={**os.environ, "XDG_RUNTIME_DIR": "/tmp"})
    if "cannot create a headless OpenGL context" in run.stderr:
        pytest.skip(run.stderr.strip())
    assert run.returncode == 0, run.stderr
    return run.stdout


@pytest.mark.slow
@pytest.mark.render
def test_bench_peer_json_has_every_path_and_raylib(guy_glb):
    result = json.loads(bench("--peer", "raylib", str(guy_glb), "--clip", "1", "--frames", "20", "--json"))
    assert set(result) == {"model", "vertices", "joints", "raylib_ms", "ms", "ms_dq", "gpu_draw_ms", "renderer"}
    for table in ("ms", "ms_dq"):  # the lab's linear blend, and dual quaternions, on every path
        assert set(result[table]) == {"tree", "palette", "gpu"}
        assert result[table]["tree"] > result[table]["palette"] > result[table]["gpu"] > 0  # (the numpy path is slowest)
    assert result["vertices"] == 5211 and result["joints"] == 28
    assert result["raylib_ms"] > 0  # .[test] installs raylib: its runner runs for real
    # the shader's skinning is in the draw, which costs more than the gpu path's CPU side (llvmpipe or a GPU alike)
    assert result["gpu_draw_ms"] > result["ms"]["gpu"] and result["renderer"]


@pytest.mark.slow
@pytest.mark.render
def test_bench_crowd_and_scaling_print_their_tables():
    out = bench("--crowd", "3", "--frames", "5")
    assert "crowd of 3 sample characters" in out and "not extrapolated" in out
    assert all(f"\n{path} " in out for path in ("tree", "palette", "gpu CPU side"))
    out = bench("--scaling", "--scaling-vertices", "500", "2000", "--scaling-joints", "20", "--frames", "3")
    rows = [line for line in out.splitlines() if line.strip()[:1].isdigit()]
    assert len(rows) == 3 and all(len(r.split("|")) == 5 for r in rows)


def test_a_mesh_whose_neighbours_share_no_joints_is_blended_per_vertex_and_skins_as_the_tree_does():
    """Random weights (the benchmark's grid): runs of one vertex, too short to pay, so the palette path takes the
    per-vertex form; it gives what the lab's tree path gives."""
    from engine.cli.bench import synthetic_character
    from engine.skinning.kernels import SHORT_RUNS
    character = synthetic_character(3000)
    assert character.data.vertex_count < SHORT_RUNS * len(character.data.blend_runs.runs)  # (the per-vertex form)
    out = {}
    for path in ("tree", "palette"):
        character.skinning_path = path
        character.animator.seek(seconds=0.01)
        character.update(0.0)
        character.draw()
        out[path] = character.vertices[:, :6].copy()
    height = np.ptp(character.data.bind_rows[:, :3], axis=0).max()
    assert np.abs(out["palette"][:, :3] - out["tree"][:, :3]).max() < 1e-5 * height
    assert np.abs(out["palette"][:, 3:] - out["tree"][:, 3:]).max() < 1e-4
    assert np.abs(out["palette"][:, :3] - character.data.bind_rows[:, :3]).max() > 1e-3 * height  # (it moved)
