import json
import subprocess
import sys

import numpy as np
import pytest

from engine.cli import main
from engine.formats import read_obj, write_htr, write_obj, write_weights
from tests.conftest import ROOT, two_joint_rig


def write_rig(tmp_path, frames=None):
    mesh, weights, htr = two_joint_rig(frames)
    write_obj(mesh, tmp_path / "bar.obj")
    write_weights(weights, tmp_path / "bar_weights.xml")
    write_htr(htr, tmp_path / "bar.htr")
    return tmp_path / "bar.obj", tmp_path / "bar_weights.xml", tmp_path / "bar.htr"


def test_info_on_each_kind(lab, capsys):
    assert main(["info", str(lab / "jab.HTR"), "--json"]) == 0
    htr = json.loads(capsys.readouterr().out)
    assert (htr["segments"], htr["frames"], htr["fps"], htr["root"], htr["rotation_order"]) == (41, 101, 30, "Hips", "ZYX")
    assert main(["info", str(lab / "guy_weights.xml"), "--json"]) == 0
    w = json.loads(capsys.readouterr().out)
    assert (w["shape_points"], w["joints"], w["max_influences"]) == (2374, 41, 5)
    assert 0.999 - 1e-9 <= w["sum_min"] and w["sum_max"] <= 1.001 + 1e-9
    assert main(["info", str(lab / "simple_rig.htr")]) == 0
    assert "segments" in capsys.readouterr().out


def test_info_on_obj(tmp_path, capsys):
    obj, _, _ = write_rig(tmp_path)
    assert main(["info", str(obj), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["vertices"] == 36 and s["faces"] == 64 and s["bbox_max"][1] == 20


@pytest.mark.parametrize("name, text, message", [
    ("bad.htr", "[Header]\nEulerRotationOrder QQQ\n[SegmentNames&Hierarchy]\nA GLOBAL\n[BasePosition]\nA 0 0 0 0 0 0 1\n",
     "{path}:[Header] EulerRotationOrder: unknown rotation order 'QQQ'; expected one of XYZ, XZY, YXZ, YZX, ZXY, ZYX"),
    ("bad.obj", "v 0 0 0\nv 1 0 0\nf 1 2 3\n", "{path}:line 3: v index 3 out of range: the file has 2 'v' lines"),
    ("bad.xml", '<deformerWeight><weights source="A"><point index="x" value="1"/></weights></deformerWeight>',
     "{path}:line 1 <point> in <weights source='A'>: index must be a non-negative integer, got 'x'"),
])
def test_info_on_a_bad_file_prints_the_message_and_exits_1(tmp_path, name, text, message):
    bad = tmp_path / name
    bad.write_text(text)
    run = subprocess.run([sys.executable, "-m", "engine", "info", str(bad)], capture_output=True, text=True, cwd=ROOT)
    assert run.returncode == 1
    assert "Traceback" not in run.stderr
    assert run.stderr.strip() == "error: " + message.format(path=bad)


def test_validate_refuses_the_lab_base_pose_as_the_bind_pose(lab, capsys):
    # jab.HTR's base pose is the jab's first frame; the weights' points are the T-pose (FORMATS.md)
    code = main(["validate", "--weights-points", "--weights", str(lab / "guy_weights.xml"), "--htr", str(lab / "jab.HTR")])
    out = capsys.readouterr().out
    assert code == 1
    assert "base pose does not fit" in out and "bound in another pose" in out and "--bind-pose FILE" in out
    assert "FAIL: 1 errors" in out


def test_validate_passes_clean_on_a_consistent_rig(tmp_path, capsys):
    obj, weights, htr = write_rig(tmp_path)
    assert main(["validate", "--obj", str(obj), "--weights", str(weights), "--htr", str(htr)]) == 0
    out = capsys.readouterr().out
    assert "WARNING" not in out and "PASS: 0 errors, 0 warnings" in out


def test_validate_fails_when_the_mesh_has_fewer_vertices_than_the_weights_index(tmp_path, capsys):
    obj, weights, htr = write_rig(tmp_path)
    mesh = read_obj(obj)
    keep = mesh.triangles[(mesh.corner_v[mesh.triangles] < 20).all(axis=1)]
    mesh.positions = mesh.positions[:20]
    mesh.triangles = keep
    write_obj(mesh, tmp_path / "small.obj")
    code = main(["validate", "--obj", str(tmp_path / "small.obj"), "--weights", str(weights), "--htr", str(htr)])
    assert code == 1
    assert "ERROR" in capsys.readouterr().out


def test_pose_writes_the_skinned_mesh_with_the_input_topology(tmp_path):
    frames = np.zeros((2, 2, 7))
    frames[..., 6] = 1
    frames[1, 1, 5] = 90
    obj, weights, htr = write_rig(tmp_path, frames)
    out = tmp_path / "posed.obj"
    assert main(["pose", "--obj", str(obj), "--weights", str(weights), "--htr", str(htr), "--frame", "1",
                 "--out", str(out)]) == 0
    posed, bind = read_obj(out), read_obj(obj)
    assert posed.vertex_count == bind.vertex_count
    np.testing.assert_array_equal(posed.corner_v[posed.triangles], bind.corner_v[bind.triangles])
    np.testing.assert_allclose(posed.positions[-1], [-10, 9, 1], atol=1e-5)  # top corner (-1, 20, 1) turned about z at y=10
    assert len(posed.normals) > 0
    np.testing.assert_allclose(np.linalg.norm(posed.normals, axis=1), 1, atol=1e-5)
    assert main(["pose", "--obj", str(obj), "--weights", str(weights), "--htr", str(htr), "--frame", "7",
                 "--out", str(out)]) == 1


def test_bench_prints_the_skinning_table(capsys):
    assert main(["bench", "--only", "skinning", "--sizes", "300", "--repeat", "1"]) == 0
    out = capsys.readouterr().out
    for label in ("(a) naive loop", "(b) per-joint tree", "(c) palette", "(d) gpu: CPU side (pose)", "ms/frame"):
        assert label in out


def test_the_engine_never_imports_the_game():
    import re
    offenders = [str(p.relative_to(ROOT)) for p in (ROOT / "engine").rglob("*.py")
                 if re.search(r"^\s*(from|import)\s+game\b", p.read_text(), re.M)]
    assert offenders == []


def test_the_game_modules_import_each_other_without_a_cycle():
    import re
    graph = {p.stem: set(re.findall(r"^\s*from\s+game\.(\w+)\s+import", p.read_text(), re.M))
             for p in (ROOT / "game").glob("*.py")}

    def reaches(start: str, goal: str, seen: set[str]) -> bool:
        return any(n == goal or (n not in seen and reaches(n, goal, seen | {n})) for n in graph.get(start, ()))
    cycles = [m for m in graph if reaches(m, m, {m})]
    assert cycles == [], cycles


def test_info_joints_lists_the_joint_tree_under_each_parent(capsys):
    from engine.cli import main
    assert main(["info", "--joints", str(ROOT / "assets" / "guy_walk.htr"), "--json"]) == 0
    joints = json.loads(capsys.readouterr().out)["joints"]
    assert joints[0] == {"name": "Hips", "parent": None, "depth": 0, "position": [0.0, 95.0, 0.0], "humanoid": "Hips"}
    by_name = {j["name"]: j for j in joints}
    assert all(j["depth"] == by_name[j["parent"]]["depth"] + 1 for j in joints if j["parent"])
    assert by_name["HeadTop_End"]["humanoid"] is None and by_name["LeftUpLeg"]["humanoid"] == "LeftUpLeg"
    assert main(["info", "--joints", str(ROOT / "assets" / "guy_walk.htr")]) == 0
    text = capsys.readouterr().out.splitlines()
    assert text[0].endswith(": 27 joints, 22 of them humanoid parts (matched by part when retargeting: no map needed "
                            "for those)")
    assert text[1] == "  Hips  (0.0, 95.0, 0.0)" and text[2].startswith("    Spine  (")  # (Mixamo's: no "= part")


def test_info_joints_says_each_joints_humanoid_part_in_another_convention(tmp_path, capsys):
    from engine.animation.clip import AnimationClip, Skeleton
    from engine.animation.htr_export import clip_to_htr
    from engine.animation.retarget import retarget
    from engine.cli import main
    from engine.formats.htr import write_htr
    from tests.test_retarget import renamed
    skeleton, walk = AnimationClip.load(ROOT / "assets" / "guy_walk.htr")
    unreal = renamed(skeleton, "unreal")
    write_htr(clip_to_htr(unreal, retarget(walk, skeleton, unreal, keep_feet=False)[0]), tmp_path / "unreal.htr")
    assert main(["info", "--joints", str(tmp_path / "unreal.htr")]) == 0
    text = capsys.readouterr().out
    assert "thigh_l  (" in text and "= LeftUpLeg" in text and "head_end  (" in text
    nameless = Skeleton([f"j{k}" for k in range(len(skeleton))], skeleton.parents, skeleton.bind_local)
    write_htr(clip_to_htr(nameless, retarget(walk, skeleton, nameless, keep_feet=False)[0]), tmp_path / "nameless.htr")
    assert main(["info", "--joints", str(tmp_path / "nameless.htr"), "--json"]) == 0
    joints = {j["name"]: j for j in json.loads(capsys.readouterr().out)["joints"]}
    assert joints["j0"]["humanoid"] == "Hips" and joints["j0"]["by_shape"] and "by_shape" not in joints["j6"]


def test_export_grid_help_gives_the_range_its_refusal_gives(capsys):
    import re

    from engine.cli import build_parser
    sub = next(a for a in build_parser()._actions if a.__class__.__name__ == "_SubParsersAction")
    help_text = " ".join(sub.choices["export"].format_help().split())
    low, high = re.search(r"grid of N vertices, ([\d,]*\d) to ([\d,]*\d)", help_text).groups()
    assert main(["export", f"grid:{int(high.replace(',', '')) + 1}", "--gltf", "x.glb"]) == 1
    assert f"from {low} to {high}" in capsys.readouterr().err
