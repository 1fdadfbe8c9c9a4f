"""FBX files broken the ways people's files are, made at test time by editing the shared ASCII FBX files:
each is one line naming the file and what is wrong, exit 1, nothing written; or read, with a warning saying what
was left out."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest

from tests.conftest import ROOT, SHARED
from tests.test_bad_corpus import limited_run

FBX = SHARED / "fbx"
MIXED, SAUSAGE = "maya_mixed_inherit_mode_7700_ascii.fbx", "blender_279_sausage_6100_ascii.fbx"


@pytest.fixture(scope="module")
def fbx_dir():
    if not (FBX / "README.md").exists():
        pytest.skip(f"no FBX test files at {FBX} (third-party files; set SKINNING_SHARED)")
    return FBX


def first_number(text: str, after: str, value: str) -> str:
    """``text`` with the first number after each ``after`` replaced by ``value``."""
    return re.sub(re.escape(after) + r"([^-0-9a-z]*)([-0-9.e]+)", lambda m: after + m.group(1) + value, text)


def all_terminators(text: str) -> str:
    """Every PolygonVertexIndex entry made a polygon's last corner (negative): no face has three corners."""
    def flip(m):
        values = [int(v) for v in re.sub(r"\s+", "", m.group(1)).split(",") if v]
        return "PolygonVertexIndex: " + ",".join(str(-v - 1 if v >= 0 else v) for v in values)
    return re.sub(r"PolygonVertexIndex: ([-0-9,\s]+?)(?=\n\t\t[A-Za-z])", flip, text)


def deleted_mesh_object(text: str) -> str:
    """The mesh's Model object removed, its geometry and connections kept (as a careless export does)."""
    return re.sub(r'\tModel: 1911926932576, "Model::pCube1", "Mesh" \{.*?\n\t\}\n', "", text, flags=re.S)


CASES = {  # name: (source, edit, phrase of the error)
    "nan_control_point": (SAUSAGE, lambda t: first_number(t, "Vertices: ", "nan"), "control points"),
    "inf_control_point": (SAUSAGE, lambda t: first_number(t, "Vertices: ", "inf"), "control points"),
    "huge_control_point": (MIXED, lambda t: first_number(t, "Vertices: *414 {\n\t\t\ta: ", "1e308"), "control points"),
    "nan_curve": (MIXED, lambda t: first_number(t, "KeyValueFloat: *2 {\n\t\t\ta: ", "nan"), "animation stack"),
    "inf_curve": (MIXED, lambda t: first_number(t, "KeyValueFloat: *2 {\n\t\t\ta: ", "inf"), "animation stack"),
    "huge_curve": (MIXED, lambda t: first_number(t, "KeyValueFloat: *2 {\n\t\t\ta: ", "1e308"), "animation stack"),
    "only_terminators": (SAUSAGE, all_terminators, "none with 3 or more corners"),
    "cluster_index_99999": (MIXED, lambda t: first_number(t, "Indexes: *50 {\n\t\t\ta: ", "99999"),
                            "names vertex 99999, but the mesh has 138 control points"),
}


def run(module: str, *args: str) -> subprocess.CompletedProcess:
    return limited_run([sys.executable, "-m", module, *args])


@pytest.mark.parametrize("name", CASES)
@pytest.mark.slow
def test_a_broken_fbx_is_one_line_naming_it_in_convert_and_the_viewer(fbx_dir, tmp_path, name):
    source, edit, phrase = CASES[name]
    model = tmp_path / f"{name}.fbx"
    model.write_text(edit((fbx_dir / source).read_text()))
    converted = run("engine", "convert", str(model), "--out", str(tmp_path / "out"))
    lines = [x for x in converted.stderr.strip().splitlines() if not x.startswith("warning:")]
    assert converted.returncode == 1 and len(lines) == 1, converted.stderr
    assert lines[0].startswith(f"error: {model}") and phrase in lines[0], lines[0]
    assert not (tmp_path / "out").exists()
    viewed = run("game", "view", "--headless", "--fbx", str(model), "--frames", "1", "--screenshot",
                 str(tmp_path / "shot.png"))
    assert viewed.returncode == 1 and viewed.stderr.strip().splitlines()[-1] == lines[0], viewed.stderr
    assert "invalid value" not in viewed.stderr and not (tmp_path / "shot.png").exists()


def test_an_fbx_whose_skinned_mesh_object_was_deleted_says_so(fbx_dir, tmp_path):
    model = tmp_path / "deleted.fbx"
    model.write_text(deleted_mesh_object((fbx_dir / MIXED).read_text()))
    converted = run("engine", "convert", str(model), "--out", str(tmp_path / "out"))
    assert converted.returncode == 0, converted.stderr
    assert "warning: a mesh (138 control points, skinned) hangs from no node (its object was deleted, its geometry " \
           "kept): it is not converted" in converted.stdout
    assert sorted(p.suffix for p in (tmp_path / "out").iterdir()) == [".htr"]


@pytest.mark.slow
def test_the_fuzzed_files_stay_one_line_in_the_viewer_too(fbx_dir):
    files = sorted((fbx_dir / "fuzz").glob("*.fbx"))[:12]
    for f in files:
        viewed = subprocess.run([sys.executable, "-m", "game", "view", "--headless", "--fbx", str(f), "--frames", "1"],
                                capture_output=True, text=True, cwd=ROOT, timeout=120)
        assert viewed.returncode == 1 and f.name in viewed.stderr and "Traceback" not in viewed.stderr, viewed.stderr
