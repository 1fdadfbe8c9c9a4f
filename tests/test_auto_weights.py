"""Automatic skin weights: any mesh and skeleton to the lab's weights file, every vertex weighted, close to an
artist's weights where a file has them, whatever the scale, loose parts or doubled shells."""

from __future__ import annotations

import subprocess
import sys
import warnings

import numpy as np
import pytest
from scipy import sparse

from engine.animation.clip import AnimationClip, Skeleton
from engine.errors import MismatchError
from engine.formats import read_htr, read_obj, read_weights
from engine.skinning.auto_weights import compute_weights
from engine.skinning.bind_fit import far_weights
from engine.skinning.weights_error import weight_table, weights_error
from tests.conftest import ASSETS, ROOT, SHARED

OBJ, WEIGHTS = ASSETS / "guy.obj", ASSETS / "guy_weights.xml"
CLIPS = [ASSETS / "guy_jab.htr", ASSETS / "guy_walk.htr", ASSETS / "guy_wave.htr"]


@pytest.fixture(scope="module")
def sample():
    mesh = read_obj(OBJ)
    skeleton = Skeleton.from_htr(read_htr(CLIPS[0]))
    faces = mesh.corners[:, 0][mesh.triangles]
    return mesh.positions.astype(float), faces, skeleton


def clips():
    return [AnimationClip.from_htr(read_htr(c)) for c in CLIPS]


def test_the_samples_weights_computed_from_scratch_pose_it_as_its_own_do(sample):
    points, faces, skeleton = sample
    ours = compute_weights(points, faces, skeleton)
    assert np.allclose(ours.sum(axis=1), 1.0) and ((ours > 0).sum(axis=1) <= 4).all() and (ours.sum(axis=1) > 0).all()
    error = weights_error(points, ours, weight_table(read_weights(WEIGHTS), skeleton, len(points)), skeleton, clips())
    assert error.mean <= 1.0 and error.p95 <= 3.0, error.line()
    end_sites = [j for j, n in enumerate(skeleton.names) if n.endswith("_End")]
    assert end_sites and not ours[:, end_sites].any()  # end sites deform nothing
    assert far_weights(points, sparse.csr_matrix(ours), skeleton) == []  # no finger moved by a thigh


def test_a_shared_maya_characters_weights_computed_pose_it_as_its_artists_do():
    path = SHARED / "fbx" / "maya_kenney_character_7700_binary.fbx"
    if not path.exists():
        pytest.skip("no shared FBX files (set SKINNING_SHARED)")
    from engine.convert.fbx import convert_fbx
    points, skeleton, ours, error = against_the_artists(convert_fbx(path))
    assert error.mean <= 1.0 and error.p95 <= 3.0, error.line()
    assert far_weights(points, sparse.csr_matrix(ours), skeleton) == []


def against_the_artists(character):
    """A converted character's points and rig, the weights computed for them, and their error against the file's own
    weights over its clips."""
    points, skeleton = character.mesh.positions.astype(float), character.skeleton
    ours = compute_weights(points, character.mesh.corners[:, 0][character.mesh.triangles], skeleton)
    error = weights_error(points, ours, weight_table(character.weights, skeleton, len(points)), skeleton,
                          list(character.exact.values()))
    return points, skeleton, ours, error


def test_a_root_on_the_floor_whose_bone_runs_between_the_legs_moves_nothing(tmp_path):
    """An exporter's root at the feet (the sample as a GLB: ``guy_root`` at the origin, the hips its child): its
    bone runs up between the legs, outside the mesh, so it takes no vertex. Before it did, it took the inner knees
    (0.87) and the run's p95 was 3.8% of the height; now the GLB is weighted as the OBJ and HTR are."""
    from engine.convert.gltf import convert
    from engine.convert.gltf_writer import export_glb
    from engine.skinning.sample import load_sample
    character = convert(export_glb(load_sample().data, tmp_path / "guy.glb", "guy"))
    mesh, skeleton = character.mesh, character.skeleton
    assert skeleton.names[0] == "guy_root" and skeleton.parents[1] == 0  # (the root the GLB adds, on the floor)
    points = mesh.positions.astype(float)
    ours = compute_weights(points, mesh.corners[:, 0][mesh.triangles], skeleton)
    assert not ours[:, 0].any()
    error = weights_error(points, ours, weight_table(character.weights, skeleton, len(points)), skeleton,
                          [character.exact["guy_run"]])
    assert error.mean <= 0.5 and error.p95 <= 1.5, error.line()
    from engine.skinning.auto_weights import _main_tree, _root_outside
    deforms = np.ones(len(skeleton), bool)
    corners = points[mesh.corners[:, 0][mesh.triangles]]
    assert _root_outside(skeleton, deforms, _main_tree(skeleton), corners) == 0
    v, f = box(skeleton.bind_world[1, :3, 3], (40, 40, 40))  # (a mesh that holds the hips alone says nothing)
    assert _root_outside(skeleton, deforms, _main_tree(skeleton), v[f]) is None


def test_ik_and_control_joints_named_as_engines_name_them_move_nothing(sample):
    """Unreal's mannequin keeps IK joints at the hands and feet (``ik_hand_r``, ``ik_foot_root``); other rigs say
    ``hand_IK`` or ``attach_R``: leaves at a hand that would take its vertices. They deform nothing."""
    points, faces, skeleton = sample
    hand = skeleton.index("RightHand")
    extra = ["ik_hand_r", "Hand.IK", "attach_R"]
    local = np.repeat(np.linalg.inv(skeleton.bind_world[0]) @ skeleton.bind_world[hand][None], len(extra), axis=0)
    rig = Skeleton([*skeleton.names, *extra], np.r_[skeleton.parents, [0] * len(extra)],
                   np.concatenate([skeleton.bind_local, local]))
    ours = compute_weights(points, faces, rig)
    assert not ours[:, len(skeleton):].any()
    assert np.allclose(ours[:, :len(skeleton)], compute_weights(points, faces, skeleton))  # (as if they were not there)


def _rig(names, parents, places, turns):
    """A skeleton of world places and world turns about Z (degrees), each joint's local matrix made from them."""
    world = np.tile(np.eye(4), (len(names), 1, 1))
    for j, (place, turn) in enumerate(zip(places, turns, strict=True)):
        c, s = np.cos(np.radians(turn)), np.sin(np.radians(turn))
        world[j, :3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
        world[j, :3, 3] = place
    local = np.array([world[j] if p < 0 else np.linalg.inv(world[p]) @ world[j] for j, p in enumerate(parents)])
    return Skeleton(names, np.array(parents), local)


def test_a_leaf_bone_runs_along_its_joints_own_axis_where_the_rig_has_one(sample):
    """A rig whose bones run along one local axis (Blender's +Y, Maya's +X) gives a leaf's bone that axis: a hand
    hung off the body's centre runs out along the hand, not on along the line from the body's centre (greenman's
    hands and legs, whose nubs went to the body's joint). A rig that has none (an HTR's) keeps the old rule."""
    from engine.skinning.auto_weights import bone_axis, bones_of
    names, parents = ["root", "spine", "chest", "arm", "head"], [-1, 0, 1, 1, 2]
    places = [(0, 0, 0), (0, 10, 0), (0, 20, 0), (10, 20, 0), (0, 30, 0)]
    blender = _rig(names, parents, places, [0, 0, 0, -90, 0])  # (+Y up the spine; the arm's +Y along world +X)
    assert np.allclose(bone_axis(blender), [0, 1, 0])
    bones = bones_of(blender)
    arm = bones.ends[list(bones.joint).index(3)]
    assert np.allclose(arm[1] - arm[0], [0.5 * np.hypot(10, 10), 0, 0])  # (before: on along spine→arm, up at 45°)
    maya = _rig(names, parents, places, [90, 90, 90, 0, 90])  # (+X up the spine; the arm's +X along world +X)
    assert np.allclose(bone_axis(maya), [1, 0, 0])
    assert bone_axis(sample[2]) is None  # (the sample's HTR: joints turned as the world is)
    path = SHARED / "gltf" / "greenman.glb"
    if not path.exists():
        pytest.skip("no shared glTF (set SKINNING_SHARED)")
    from engine.convert.gltf import convert
    error = against_the_artists(convert(path))[3]
    assert error.mean <= 1.1 and error.p95 <= 3.6, error.line()  # (before: 1.51 and 5.43)


def test_winding_numbers_say_inside_and_outside_of_closed_and_open_meshes():
    from engine.skinning.auto_weights import winding_numbers
    v, f = box((0, 0, 0), (2, 2, 2))
    corners = v[f]
    inside, outside = np.array([[0.0, 0.0, 0.0], [0.9, -0.5, 0.3]]), np.array([[3.0, 0.0, 0.0], [0.0, -1.5, 0.0]])
    assert np.allclose(winding_numbers(inside, corners), 1.0) and np.allclose(winding_numbers(outside, corners), 0.0)
    flipped = winding_numbers(inside, corners[:, ::-1])
    assert np.allclose(flipped, -1.0)  # (the faces' order says which side is in)
    open_top = corners[[k for k, face in enumerate(f) if not (v[face][:, 1] > 0.5).all()]]
    assert 0.3 < winding_numbers(np.array([[0.0, 0.0, 0.0]]), open_top)[0] < 0.9  # a hole: between
    small = winding_numbers(inside, corners, chunk=1)  # (chunked by triangle: the same)
    assert np.allclose(small, 1.0)


def box(center, size):
    c, s = np.asarray(center, float), np.asarray(size, float) / 2
    v = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * s + c
    f = np.array([(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1), (2, 3, 7), (2, 7, 6),
                  (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)])
    return v, f


def test_loose_pieces_are_weighted_and_move_with_their_nearest_bone(sample):
    points, faces, skeleton = sample
    world = skeleton.bind_world[:, :3, 3]
    head, hand = world[skeleton.index("Head")], world[skeleton.index("RightHand")]
    hat_v, hat_f = box(head + [0, 22, 0], [30, 8, 30])
    sword_v, sword_f = box(hand + [-25, 0, 0], [50, 3, 3])
    all_v = np.concatenate([points, hat_v, sword_v])
    all_f = np.concatenate([faces, hat_f + len(points), sword_f + len(points) + 8])
    weights = compute_weights(all_v, all_f, skeleton)
    assert (weights.sum(axis=1) > 0.999).all()
    hat, sword = weights[len(points):len(points) + 8], weights[len(points) + 8:]
    assert {skeleton.names[j] for j in hat.argmax(axis=1)} <= {"Head", "HeadTop_End", "Neck"}
    assert {skeleton.names[j] for j in sword.argmax(axis=1)} <= {"RightHand", "RightForeArm"}


def test_a_mesh_in_two_shells_weights_both_alike_and_the_result_is_scale_free(sample):
    points, faces, skeleton = sample
    doubled = compute_weights(np.concatenate([points, points]), np.concatenate([faces, faces + len(points)]), skeleton)
    np.testing.assert_allclose(doubled[:len(points)], doubled[len(points):])
    small = Skeleton(skeleton.names, skeleton.parents, skeleton.bind_local.copy())
    small.bind_local[:, :3, 3] *= 0.0012  # a 0.2 m character
    small = Skeleton(small.names, small.parents, small.bind_local)
    np.testing.assert_allclose(compute_weights(points * 0.0012, faces, small), compute_weights(points, faces, skeleton),
                               atol=1e-6)


def test_bad_inputs_are_refused_or_said_in_one_line(sample):
    points, faces, skeleton = sample
    with pytest.raises(MismatchError, match=r"the mesh and the skeleton do not overlap: the mesh spans .* a scale of"):
        compute_weights(points * 100.0, faces, skeleton, where="big.obj")
    one = Skeleton(["Only"], np.array([-1]), np.eye(4)[None])
    assert (compute_weights(points, faces, one) == 1.0).all()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        cloud = compute_weights(points[::7], None, skeleton)
    assert any("no faces: weighted on its points as a cloud" in str(w.message) for w in caught)
    assert (cloud.sum(axis=1) > 0.999).all()


@pytest.mark.slow
def test_the_written_file_validates_with_the_mesh_and_the_rig_and_plays_in_the_viewer(tmp_path):
    out = tmp_path / "auto_weights.xml"
    run = subprocess.run([sys.executable, "-m", "engine", "weights", "--obj", str(OBJ), "--htr", str(CLIPS[0]), "--out",
                          str(out), "--compare", str(WEIGHTS)], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert run.returncode == 0, run.stderr
    assert "every one weighted" in run.stdout and "mean " in run.stdout
    written = read_weights(out)  # every v line of the OBJ has its weights, summing to 1
    totals = np.zeros(read_obj(OBJ, load_materials=False).vertex_count)
    for joint in written.joints:
        np.add.at(totals, joint.indices, joint.weights)
    assert len(written.points) == len(totals) and np.allclose(totals, 1.0, atol=2e-3), totals.min()  # (3 decimals each)
    check = subprocess.run([sys.executable, "-m", "engine", "validate", "--obj", str(OBJ), "--weights", str(out),
                            "--htr", str(CLIPS[0])], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert check.returncode == 0 and "0 errors" in check.stdout, check.stdout + check.stderr
    shot = tmp_path / "auto.png"
    view = subprocess.run([sys.executable, "-m", "game", "view", "--headless", "--obj", str(OBJ), "--weights", str(out),
                           "--htr", str(CLIPS[0]), "--frames", "10", "--size", "96x96", "--screenshot", str(shot)],
                          capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert view.returncode == 0 and shot.exists(), view.stderr


def heat_picture(tmp_path, joint: str):
    from PIL import Image
    shot = tmp_path / f"heat_{joint}.png"
    run = subprocess.run([sys.executable, "-m", "game", "view", "--headless", "--heat", joint, "--size", "160x120",
                          "--frames", "2", "--screenshot", str(shot)], capture_output=True, text=True, cwd=ROOT,
                         timeout=300)
    assert run.returncode == 0, run.stderr
    image = np.asarray(Image.open(shot).convert("RGB")).astype(int)
    red = (image[..., 0] > 150) & (image[..., 1] < 90) & (image[..., 2] < 90)
    blue = (image[..., 2] > 90) & (image[..., 0] < 60) & (image[..., 1] < 90)
    return red, blue


@pytest.mark.slow
def test_the_viewer_shows_a_joints_weights_as_a_heat_map(tmp_path):
    head_red, head_blue = heat_picture(tmp_path, "Head")
    foot_red, _ = heat_picture(tmp_path, "LeftFoot")
    assert head_red.sum() > 20 and foot_red.sum() > 5 and head_blue.sum() > 5 * head_red.sum()
    rows = np.flatnonzero(head_red.any(axis=1)).mean(), np.flatnonzero(foot_red.any(axis=1)).mean()
    assert rows[0] < rows[1] - 30  # the head's weights are drawn at the top of the picture, the foot's low
    bad = subprocess.run([sys.executable, "-m", "game", "view", "--headless", "--heat", "Tail", "--frames", "1"],
                         capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert bad.returncode == 1 and "--heat Tail: no such joint" in bad.stderr and bad.stderr.count("\n") == 1


def test_a_gltf_gets_its_new_weights_in_place_and_keeps_everything_else(tmp_path, capsys):
    """A bar of two primitives under a non-joint parent (one influence set), weighted again with --out new.glb and up
    to 6 joints a vertex (two sets): the same vertices, nodes, skins, materials and animations; each vertex's
    JOINTS/WEIGHTS the computed ones, as indices into its own skin."""
    import pygltflib

    from engine.cli import main
    from engine.convert.gltf import convert, load_gltf_character
    from tests.gltf_builder import bar_rig
    source = bar_rig(tmp_path / "bar.glb")
    assert main(["weights", str(source), "--out", str(tmp_path / "new.glb"), "--max-influences", "6"]) == 0
    assert main(["weights", str(source), "--out", str(tmp_path / "new.xml"), "--max-influences", "6"]) == 0
    capsys.readouterr()
    before, after = (pygltflib.GLTF2().load(str(p)) for p in (source, tmp_path / "new.glb"))
    assert [n.name for n in after.nodes] == [n.name for n in before.nodes] and after.skins == before.skins
    assert [a.name for a in after.animations] == [a.name for a in before.animations]
    assert after.materials == before.materials and len(after.meshes[0].primitives) == 2
    for old_primitive, new_primitive in zip(before.meshes[0].primitives, after.meshes[0].primitives, strict=True):
        old, new = old_primitive.attributes, new_primitive.attributes
        assert new.POSITION == old.POSITION and new.JOINTS_0 != old.JOINTS_0 and getattr(new, "WEIGHTS_1", None)
    ours = convert(tmp_path / "new.glb")
    assert np.array_equal(ours.mesh.positions, convert(source).mesh.positions)  # the same vertices, in order
    count = len(ours.mesh.positions)
    from_glb = weight_table(ours.weights, ours.skeleton, count)
    from_xml = weight_table(read_weights(tmp_path / "new.xml"), ours.skeleton, count)
    assert np.abs(from_glb - from_xml).max() < 2e-3  # (the XML holds three decimals, as Maya writes them)
    played = load_gltf_character(tmp_path / "new.glb")
    assert np.isfinite(played.pose_mesh(frame=3).positions).all()
    assert main(["weights", "--obj", str(ASSETS / "guy.obj"), "--htr", str(ASSETS / "guy_jab.htr"), "--out",
                 str(tmp_path / "x.glb")]) == 1
    assert "a .glb is written for a glTF/GLB model" in capsys.readouterr().err


def test_a_weight_painted_on_the_wrong_part_is_found_and_validate_names_it(tmp_path, sample, capsys):
    """A slip of the brush (a fingertip weighted to the opposite foot) is what ``far_weights`` finds and ``validate``
    warns of, naming the vertex and both joints; the sample's own weights have none."""
    from engine.cli import main
    from engine.formats.weights import write_weights
    points, _, skeleton = sample
    weights = read_weights(WEIGHTS)
    table = weight_table(weights, skeleton, len(points))
    assert far_weights(points, sparse.csr_matrix(table), skeleton) == []
    hand, foot = skeleton.index("RightHand"), skeleton.index("LeftFoot")
    tip = int(np.argmax(points[:, 0] * np.sign(skeleton.bind_world[hand, 0, 3])))  # the farthest point on the hand's side
    assert table[tip, hand] > 0.5
    table[tip] = 0.0
    table[tip, foot] = 1.0
    slips = far_weights(points, sparse.csr_matrix(table), skeleton)
    assert [(s.vertex, s.joint) for s in slips] == [(tip, "LeftFoot")] and slips[0].nearest != "LeftFoot"
    from engine.skinning.auto_weights import weights_file
    path = tmp_path / "slipped.xml"
    write_weights(weights_file(table, skeleton, points), path)
    assert main(["validate", "--obj", str(OBJ), "--weights", str(path), "--htr", str(CLIPS[0])]) == 0
    out = capsys.readouterr().out
    assert f"v {tip + 1} at" in out and "to LeftFoot" in out and "WARNING 1 weights move a vertex" in out, out
