"""Files as people have them: a mesh in its file twice, v lines in another order than the weights, a base
pose that is no bind pose, FBX and glTF joints that scale unevenly, rigid parts animated by their nodes, instances.

The odd files are made at test time from the project's own sample character or by editing a shared FBX."""

from __future__ import annotations

import re
import shutil
import warnings

import numpy as np
import pytest

from engine.cli import main
from engine.errors import MismatchError
from engine.formats.htr import read_htr, write_htr
from engine.formats.obj import read_obj, write_obj
from engine.formats.weights import read_weights, write_weights
from engine.skinning import SkinnedGameObject
from tests.conftest import ASSETS, SHARED

OBJ, WEIGHTS, WALK, IDLE = ASSETS / "guy.obj", ASSETS / "guy_weights.xml", ASSETS / "guy_walk.htr", ASSETS / "guy_idle.htr"
FBX = SHARED / "fbx"


def doubled_obj(path):
    """The sample's OBJ with its v lines written twice and a second set of faces on the copy (as the course's guy.obj)."""
    lines = OBJ.read_text().splitlines()
    v = [line for line in lines if line.startswith("v ")]
    last_v = max(i for i, line in enumerate(lines) if line.startswith("v "))

    def shifted(face: str) -> str:
        return "f " + " ".join("/".join([str(int(c.split("/")[0]) + len(v))] + c.split("/")[1:]) for c in face.split()[1:])
    faces = [shifted(line) for line in lines if line.startswith("f ")]
    path.write_text("\n".join(lines[: last_v + 1] + v + lines[last_v + 1:] + faces) + "\n")
    for beside in ("guy.mtl", "guy.png"):  # its material, as the original has it
        shutil.copy(ASSETS / beside, path.parent / beside)
    return path, len(v)


def zero_base_htr(path, source=WALK):
    """``source`` as a student's exporter writes it: every [BasePosition] translation 0, the offsets in the frames."""
    htr = read_htr(source)
    htr.frames[:, :, :3] += htr.base[:, None, :3]
    htr.base[:, :3] = 0.0
    write_htr(htr, path)
    return path


def height(positions) -> float:
    return float(np.ptp(positions, axis=0).max())


# -- weights for every vertex the file draws ----------------------------------------------------------------------
def test_a_mesh_in_its_file_twice_poses_both_shells_alike_at_every_frame(tmp_path):
    obj, n = doubled_obj(tmp_path / "double.obj")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        character = SkinnedGameObject.load(obj, WEIGHTS, WALK)
    said = [str(w.message) for w in caught]
    assert any(f"{n} unweighted vertices coincide with weighted ones and take their weights" in m for m in said), said
    assert any(f"v {n + 1}–{2 * n} repeat v 1–{n}: the mesh is in the file twice" in m for m in said), said
    for frame in range(character.animator.current.num_frames):
        p = character.pose_mesh(frame=frame).positions
        np.testing.assert_array_equal(p[:n], p[n:])
    moved = character.pose_mesh(frame=8).positions
    assert np.abs(moved[n:] - read_obj(obj).positions[n:]).max() > 5.0  # the copy moves: no frozen ghost


def test_validate_names_the_duplicated_shell_and_what_still_has_no_weight(tmp_path, capsys):
    obj, n = doubled_obj(tmp_path / "double.obj")
    assert main(["validate", "--obj", str(obj), "--weights", str(WEIGHTS), "--htr", str(WALK)]) == 0
    out = capsys.readouterr().out
    assert f"v {n + 1}–{2 * n} repeat v 1–{n}: the mesh is in the file twice" in out
    assert "have no weight" not in out
    # with the file's own indices only, the copy has no weight, and validate lists which v lines
    assert main(["validate", "--obj", str(obj), "--weights", str(WEIGHTS), "--htr", str(WALK), "--bind", "index"]) == 0
    out = capsys.readouterr().out
    assert f"{n} vertices have no weight (they follow the character's root): v {n + 1}, {n + 2}" in out
    assert f"v {n + 1}–{2 * n} repeat v 1–{n}: the mesh is in the file twice" in out  # from the v lines alone


def shuffled(tmp_path):
    """The sample's OBJ with its v lines in another order (faces follow), and the permutation."""
    mesh = read_obj(OBJ)
    order = np.random.default_rng(7).permutation(mesh.vertex_count)  # new line k holds old vertex order[k]
    new_of_old = np.argsort(order)
    mesh.positions = mesh.positions[order]
    mesh.corners[:, 0] = new_of_old[mesh.corners[:, 0]]
    write_obj(mesh, tmp_path / "shuffled.obj")
    return tmp_path / "shuffled.obj", order


def test_v_lines_in_another_order_are_bound_by_position_against_the_weights_points(tmp_path):
    obj, order = shuffled(tmp_path)
    reference = SkinnedGameObject.load(OBJ, WEIGHTS, WALK).pose_mesh(frame=8).positions
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        auto = SkinnedGameObject.load(obj, WEIGHTS, WALK)
    assert any("bound by position" in str(w.message) for w in caught)
    np.testing.assert_allclose(auto.pose_mesh(frame=8).positions, reference[order], atol=1e-9)
    explicit = SkinnedGameObject.load(obj, WEIGHTS, WALK, bind="position")
    np.testing.assert_allclose(explicit.pose_mesh(frame=8).positions, reference[order], atol=1e-9)


def test_position_binding_is_refused_when_the_points_are_in_another_pose(tmp_path, capsys):
    weights = read_weights(WEIGHTS)
    weights.points = weights.points + [0.0, 12.0, 0.0]  # the shape somewhere else: not this mesh as it stands
    write_weights(weights, tmp_path / "moved_weights.xml")
    obj, _ = shuffled(tmp_path)
    assert main(["pose", "--obj", str(obj), "--weights", str(tmp_path / "moved_weights.xml"), "--htr", str(WALK),
                 "--frame", "3", "--out", str(tmp_path / "p.obj"), "--bind", "position"]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"error: {tmp_path / 'moved_weights.xml'}: --bind position: v line ")
    assert "the points are not this mesh in this pose" in err and len(err.splitlines()) == 1
    # auto does not bind by points in another pose: the doubled course mesh keeps its index binding
    obj, n = doubled_obj(tmp_path / "double.obj")
    character = SkinnedGameObject.load(obj, tmp_path / "moved_weights.xml", WALK)
    assert character.binding.match.mode == "index" and len(character.binding.match.filled) == n


# -- a base pose that cannot be a bind pose --------------------------------------------------------------------------
def test_zero_base_translations_fail_validate_and_are_refused_by_pose_and_the_viewer(tmp_path, capsys):
    htr = zero_base_htr(tmp_path / "zero.htr")
    files = ["--obj", str(OBJ), "--weights", str(WEIGHTS), "--htr", str(htr)]
    assert main(["validate", *files]) == 1
    out = capsys.readouterr().out
    assert "ERROR   the skeleton's base pose has no size: all 27 joints stand on one point" in out
    assert "--bind-pose FILE" in out
    assert main(["pose", *files, "--frame", "3", "--out", str(tmp_path / "p.obj")]) == 1
    line = capsys.readouterr().err.strip()
    assert line.startswith(f"error: {htr}: the skeleton's base pose has no size") and len(line.splitlines()) == 1
    assert not (tmp_path / "p.obj").exists()
    from game.app import main as game
    assert game(["view", "--headless", *files, "--frames", "1"]) == 1
    assert capsys.readouterr().err.strip() == line
    with pytest.raises(MismatchError, match="no size"):
        SkinnedGameObject.load(OBJ, WEIGHTS, htr)


def test_a_skeleton_that_does_not_fit_the_mesh_is_refused(tmp_path, capsys):
    htr = read_htr(WALK)
    htr.base[:, 3:6] += 35.0  # every joint turned 35 degrees about each axis: the limbs swing away from their skin
    write_htr(htr, tmp_path / "twisted.htr")
    assert main(["validate", "--obj", str(OBJ), "--weights", str(WEIGHTS), "--htr", str(tmp_path / "twisted.htr")]) == 1
    assert "does not fit" in capsys.readouterr().out


@pytest.mark.parametrize("bind_pose", ["htr", pytest.param("glb", marks=pytest.mark.slow)])
def test_with_bind_pose_the_clip_poses_as_the_one_written_with_proper_base_positions(tmp_path, bind_pose):
    htr = zero_base_htr(tmp_path / "zero.htr")
    if bind_pose == "htr":
        source = IDLE  # another clip of the same rig: its base pose is the bind pose
    else:
        source = tmp_path / "guy.glb"
        assert main(["export", "sample", "--gltf", str(source)]) == 0
    proper = SkinnedGameObject.load(OBJ, WEIGHTS, WALK)
    for frame in (0, 9, 21):
        assert main(["pose", "--obj", str(OBJ), "--weights", str(WEIGHTS), "--htr", str(htr), "--bind-pose",
                     str(source), "--frame", str(frame), "--out", str(tmp_path / "p.obj")]) == 0
        mine = read_obj(tmp_path / "p.obj").positions
        expected = proper.pose_mesh(frame=frame).positions
        assert np.abs(mine - expected).max() <= 1e-4 * height(expected)
    assert main(["validate", "--obj", str(OBJ), "--weights", str(WEIGHTS), "--htr", str(htr), "--bind-pose",
                 str(source)]) == 0


# -- FBX and glTF exact where the lab's formats cannot hold them ------------------------------------------------------
DIRECT = [  # file, stack, reference OBJ, time (s), fps: the uneven-scale and inherit-mode files included
    ("maya_game_sausage_7500_binary_combined", "deform", "maya_game_sausage_deform_8", 48 / 24, 24),
    ("maya_game_sausage_7500_binary_combined", "deform", "maya_game_sausage_deform_15", 55 / 24, 24),
    ("maya_game_sausage_7500_binary_combined", "spin", "maya_game_sausage_spin_15", 35 / 24, 24),
    ("maya_kenney_character_7700_binary", "Take 001", "maya_kenney_character_9", 9 / 24, 24),
    ("max_transformed_skin_7500_binary", "Take 001", "max_transformed_skin_15", 15 / 30, 30),
    ("blender_279_sausage_7400_binary", "Skeleton|Spin", "blender_279_sausage_spin_15", 15 / 24, 24),
    ("maya_dq_weights_7500_binary", "Take 001", "maya_dq_weights_18", 18 / 24, 24),
] + [("maya_mixed_inherit_mode_7700_ascii", "Take 001", f"maya_mixed_inherit_mode_{k}", k / 24, 24) for k in range(8)]


@pytest.fixture(scope="module")
def fbx_dir():
    if not (FBX / "README.md").exists():
        pytest.skip(f"no FBX test files at {FBX} (third-party files; set SKINNING_SHARED)")
    return FBX


def reference(fbx_dir, stem, name, fps):
    from engine.convert.fbx_scene import load_fbx
    from tests.test_fbx import reference_in_engine_space
    scene = load_fbx(fbx_dir / f"{stem}.fbx", fps)
    return scene, reference_in_engine_space(fbx_dir / f"{name}.obj", scene.conversion)


@pytest.mark.parametrize("stem, stack, name, time, fps", DIRECT, ids=[r[2] for r in DIRECT])
def test_pose_straight_from_the_fbx_matches_the_authoring_tool(fbx_dir, tmp_path, stem, stack, name, time, fps):
    scene, (expected, ordered, _) = reference(fbx_dir, stem, name, fps)
    start = next(s.begin for s in scene.stacks if s.name == stack)
    frames = next(len(s.world) for s in scene.stacks if s.name == stack)
    frame = min(int(round((time - start) * fps)), frames - 1)
    assert main(["pose", "--fbx", str(fbx_dir / f"{stem}.fbx"), "--anim", stack, "--fps", str(fps), "--frame",
                 str(frame), "--out", str(tmp_path / "posed.obj")]) == 0
    mine = read_obj(tmp_path / "posed.obj", load_materials=False).positions
    if ordered:
        error = float(np.abs(mine - expected).max())
    else:
        from scipy.spatial import cKDTree
        error = max(float(cKDTree(expected).query(mine)[0].max()), float(cKDTree(mine).query(expected)[0].max()))
    assert error <= 1e-4 * height(expected), (error, height(expected))


def test_the_viewer_plays_the_fbx_clips_exactly(fbx_dir):
    from engine.convert.fbx import load_fbx_character
    character = load_fbx_character(fbx_dir / "maya_mixed_inherit_mode_7700_ascii.fbx", 24)
    assert character.animator.current.stretch is not None  # the viewer's --fbx: the exact clips, scale and shear kept
    scene, (expected, _, _) = reference(fbx_dir, "maya_mixed_inherit_mode_7700_ascii", "maya_mixed_inherit_mode_5", 24)
    character.skinning_path = "palette"
    assert np.abs(character.pose_mesh(frame=5).positions - expected).max() <= 1e-4 * height(expected)


def test_convert_measures_what_its_htr_files_lose_and_names_the_direct_path(fbx_dir, tmp_path, capsys):
    model = fbx_dir / "maya_mixed_inherit_mode_7700_ascii.fbx"
    assert main(["convert", str(model), "--out", str(tmp_path / "out"), "--fps", "24"]) == 0
    out = capsys.readouterr().out
    line = next(x for x in out.splitlines() if x.startswith("warning: the lab's HTR cannot hold"))
    worst = float(re.search(r"up to ([0-9.]+) cm \(([0-9.e+-]+) of the height\)", line).group(1))
    share = float(re.search(r"up to [0-9.]+ cm \(([0-9.e+-]+) of the height\)", line).group(1))
    assert share > 1e-3 and f"--fbx {model}" in line and re.search(r"at frame \d+ of 'Take_001', on \w+", line)
    # the figure is what the written files really do: pose them at that frame against the file's own mesh
    frame = int(re.search(r"at frame (\d+)", line).group(1))
    folder = tmp_path / "out"
    assert main(["pose", "--obj", str(folder / "maya_mixed_inherit_mode_7700_ascii.obj"), "--weights",
                 str(folder / "maya_mixed_inherit_mode_7700_ascii_weights.xml"), "--htr",
                 str(folder / "maya_mixed_inherit_mode_7700_ascii_Take_001.htr"), "--frame", str(frame),
                 "--out", str(tmp_path / "p.obj")]) == 0
    _, (expected, _, _) = reference(fbx_dir, "maya_mixed_inherit_mode_7700_ascii", f"maya_mixed_inherit_mode_{frame}", 24)
    off = np.linalg.norm(read_obj(tmp_path / "p.obj").positions - expected, axis=1).max()
    assert off == pytest.approx(worst, rel=0.01, abs=1e-3)
    capsys.readouterr()
    assert main(["convert", str(fbx_dir / "maya_kenney_character_7700_binary.fbx"), "--out", str(tmp_path / "k")]) == 0
    assert re.search(r"note: the written files pose within \S+ cm \(\S+ of the height\) of the file's own pose over all "
                     r"\d+ frames", capsys.readouterr().out)


def test_gltf_joints_that_scale_unevenly_pose_exactly_straight_from_the_file(tmp_path, capsys):
    from tests.gltf_builder import bar_rig
    from tests.gltf_reference import clip_start, skinned_positions
    model = bar_rig(tmp_path / "uneven.glb", uneven=True)
    for k in (0, 9, 17, 30):
        assert main(["pose", "--gltf", str(model), "--anim", "cubic", "--frame", str(k), "--out",
                     str(tmp_path / "p.obj")]) == 0
        expected = skinned_positions(model, 1, clip_start(model, 1) + k / 30.0) * 100.0
        assert np.abs(read_obj(tmp_path / "p.obj").positions - expected).max() <= 1e-4 * height(expected)
    capsys.readouterr()
    assert main(["convert", str(model), "--out", str(tmp_path / "out")]) == 0
    assert "warning: the lab's HTR cannot hold this file's joint scale" in capsys.readouterr().out


# -- rigid parts, instances -----------------------------------------------------------------------------------------
def rigid_parts(fbx_dir, path):
    """The ASCII sausage with its skin taken off and its mesh hung under the Middle bone: a part its node animates."""
    text = (fbx_dir / "blender_279_sausage_6100_ascii.fbx").read_text()
    text = text.replace('\tConnect: "OO", "Deformer::Skin Skin", "Model::Skin"\n', "")
    text = text.replace('\tConnect: "OO", "Model::Skin", "Model::Scene"\n', '\tConnect: "OO", "Model::Skin", "Model::Middle"\n')
    path.write_text(text)
    return path


def test_a_mesh_animated_by_its_node_converts_to_files_that_move(fbx_dir, tmp_path, capsys):
    from engine.convert.fbx_scene import load_fbx
    model = rigid_parts(fbx_dir, tmp_path / "rigid.fbx")
    assert main(["convert", str(model), "--out", str(tmp_path / "out"), "--fps", "24"]) == 0
    assert "move with their own nodes: each such node became a joint" in capsys.readouterr().out
    scene = load_fbx(model, 24)
    piece = scene.meshes[0]
    stack = next(s for s in scene.stacks if s.name == "Spin")
    moved = 0.0
    for frame in (0, 6, 12):
        assert main(["pose", "--obj", str(tmp_path / "out" / "rigid.obj"), "--weights", str(tmp_path / "out" /
                     "rigid_weights.xml"), "--htr", str(tmp_path / "out" / "rigid_Spin.htr"), "--frame", str(frame),
                     "--out", str(tmp_path / "p.obj")]) == 0
        mine = read_obj(tmp_path / "p.obj").positions
        to_world = stack.world[frame, piece.node] @ np.linalg.inv(scene.node_rest_world[piece.node]) @ \
            piece.geometry_to_world
        expected = (piece.positions @ to_world[:3, :3].T + to_world[:3, 3]) * 100.0
        assert np.abs(mine - expected).max() <= 1e-4 * height(expected)
        moved = max(moved, float(np.abs(mine - read_obj(tmp_path / "out" / "rigid.obj").positions).max()))
    assert moved > 5.0  # cm: it is no static mesh


def instanced(fbx_dir, path):
    """The mixed-inherit-mode file with its skinned mesh hung from a second node 5 units along x."""
    text = (fbx_dir / "maya_mixed_inherit_mode_7700_ascii.fbx").read_text()
    block = re.search(r'\tModel: 1911926932576, "Model::pCube1", "Mesh" \{.*?\n\t\}\n', text, re.S)
    copy = block.group(0).replace("1911926932576", "1911926932999").replace("pCube1", "pCube2").replace(
        '"Lcl Translation", "Lcl Translation", "", "AL7",0,0,0', '"Lcl Translation", "Lcl Translation", "", "AL7",5,0,0')
    text = text[:block.end()] + copy + text[block.end():]
    links = [line for line in text.split("\n") if line.strip().startswith('C: "OO"') and line.endswith(",1911926932576")]
    at = text.index("Connections:  {\n") + len("Connections:  {\n")
    added = '\tC: "OO",1911926932999,0\n' + "".join(line.replace("1911926932576", "1911926932999") + "\n" for line in links)
    path.write_text(text[:at] + added + text[at:])
    return path


def test_every_instance_of_a_skinned_mesh_is_converted_and_moves_with_it(fbx_dir, tmp_path):
    from engine.convert.converted import playable
    from engine.convert.fbx import convert_fbx
    single = convert_fbx(fbx_dir / "maya_mixed_inherit_mode_7700_ascii.fbx", fps=24)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        both = convert_fbx(instanced(fbx_dir, tmp_path / "two.fbx"), fps=24)
        character = playable(both, "two")
    n = single.mesh.vertex_count
    assert both.mesh.vertex_count == 2 * n
    for frame in range(8):  # the second instance is the first one's deformed shape, 5 cm along x, at every frame
        p = character.pose_mesh(frame=frame).positions
        offset = p[n:] - p[:n]
        np.testing.assert_allclose(offset, np.broadcast_to(offset[0], offset.shape), atol=1e-4)
        assert np.linalg.norm(offset[0]) == pytest.approx(5.0, abs=1e-4)
    assert both.clips and not any("another bind pose" in note for note in both.notes)
