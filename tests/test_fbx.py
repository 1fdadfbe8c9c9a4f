"""FBX straight in: each shared FBX converts, and ``pose`` at the reference's time matches the deformed mesh the
authoring tool (Maya, Blender, 3ds Max) exported itself, to 1e-4 of the model's height."""

from __future__ import annotations

import re
import subprocess
import sys

import numpy as np
import pytest

from engine.cli import main
from engine.formats.htr import read_htr
from engine.formats.obj import read_obj
from tests.conftest import ROOT, SHARED

FBX = SHARED / "fbx"
# the lab's HTR has one scale per joint and frame: a stack that scales a joint unevenly cannot be carried
NON_UNIFORM = pytest.mark.xfail(strict=True, reason="non-uniform joint scale: HTR carries one scale per joint")
# file, stack, reference OBJ, time (s), fps of the file
REFERENCES = [
    ("maya_kenney_character_7700_binary", "Take_001", "maya_kenney_character_4", 4 / 24, 24),
    ("maya_kenney_character_7700_binary", "Take_001", "maya_kenney_character_9", 9 / 24, 24),
    ("blender_279_sausage_7400_binary", "Skeleton_Base", "blender_279_sausage_base_0", 0.0, 24),
    ("blender_279_sausage_7400_binary", "Skeleton_Spin", "blender_279_sausage_spin_15", 15 / 24, 24),
    ("blender_279_sausage_7400_binary", "Skeleton_Wiggle", "blender_279_sausage_wiggle_20", 20 / 24, 24),
    ("blender_279_sausage_6100_ascii", "Base", "blender_279_sausage_base_0", 0.0, 24),
    ("blender_279_sausage_6100_ascii", "Wiggle", "blender_279_sausage_wiggle_20", 20 / 24, 24),
    ("maya_game_sausage_7500_binary_combined", "wiggle", "maya_game_sausage_wiggle_10", 10 / 24, 24),
    ("maya_game_sausage_7500_binary_combined", "wiggle", "maya_game_sausage_wiggle_18", 18 / 24, 24),
    ("maya_game_sausage_7500_binary_combined", "spin", "maya_game_sausage_spin_7", 27 / 24, 24),
    ("maya_game_sausage_7500_binary_combined", "spin", "maya_game_sausage_spin_15", 35 / 24, 24),
    pytest.param("maya_game_sausage_7500_binary_combined", "deform", "maya_game_sausage_deform_8", 48 / 24, 24,
                 marks=NON_UNIFORM),
    pytest.param("maya_game_sausage_7500_binary_combined", "deform", "maya_game_sausage_deform_15", 55 / 24, 24,
                 marks=NON_UNIFORM),
    ("max_transformed_skin_7500_binary", "Take_001", "max_transformed_skin_5", 5 / 30, 30),
    ("max_transformed_skin_7500_binary", "Take_001", "max_transformed_skin_15", 15 / 30, 30),
    ("blender_293_half_skinned_7400_binary", "rest", "blender_293_half_skinned", 0.0, 24),
]


@pytest.fixture(scope="module")
def fbx_dir():
    if not (FBX / "README.md").exists():
        pytest.skip(f"no FBX test files at {FBX} (third-party files; set SKINNING_SHARED)")
    return FBX


def values_of(reference) -> tuple:
    """A REFERENCES row's values (a ``pytest.param`` holds them in ``.values``)."""
    return reference.values if hasattr(reference, "values") else reference


def convert_all(fbx_dir, make_folder) -> dict:
    """Each FBX converted once (into ``make_folder(stem)``), with the stacks' start times and the file-to-engine space
    conversion."""
    from engine.convert.converted import write_character
    from engine.convert.fbx import convert_fbx
    from engine.convert.fbx_scene import load_fbx
    out = {}
    for stem, fps in {(values_of(r)[0], values_of(r)[4]) for r in REFERENCES}:
        folder = make_folder(stem)
        character = convert_fbx(fbx_dir / f"{stem}.fbx", fps=fps)
        write_character(character, folder / "out", f"{stem}.fbx")
        scene = load_fbx(fbx_dir / f"{stem}.fbx", fps)
        starts = {re.sub(r"\W+", "_", s.name).strip("_"): s.begin for s in scene.stacks}
        out[stem] = (folder / "out", starts, scene.conversion, character.notes)
    return out


@pytest.fixture(scope="module")
def converted(fbx_dir, tmp_path_factory):
    return convert_all(fbx_dir, tmp_path_factory.mktemp)


def reference_in_engine_space(path, conversion) -> tuple[np.ndarray, bool, float]:
    """The reference's vertices in the engine's space (cm, Y up), whether they follow the FBX's control-point
    order, and the tolerance the reference asks for (in its own units) if any."""
    text = path.read_text(errors="replace")
    positions = read_obj(path, load_materials=False).positions
    p = (positions @ conversion[:3, :3].T + conversion[:3, 3]) * 100.0
    tolerance = re.search(r"ufbx:tolerance=([0-9.e-]+)", text)
    return p, "ufbx:bad_order" not in text, float(tolerance.group(1)) if tolerance else 0.0


def _id(r) -> str:
    values = values_of(r)
    return f"{values[2]}-{values[0].rsplit('_', 2)[-2]}"


@pytest.mark.parametrize("stem, clip, reference, time, fps", REFERENCES, ids=[_id(r) for r in REFERENCES])
def test_pose_matches_the_authoring_tools_own_deformed_mesh(converted, fbx_dir, tmp_path, stem, clip, reference,
                                                            time, fps):
    error, height = pose_error(converted, fbx_dir, tmp_path, stem, clip, reference, time, fps)
    assert error <= 1e-4 * height, (error, height)


def pose_error(converted, fbx_dir, tmp_path, stem, clip, reference, time, fps) -> tuple[float, float]:
    """``pose`` of the converted files at the reference's time against the tool's own mesh: the largest distance (cm)
    and the model's height."""
    folder, starts, conversion, notes = converted[stem]
    htr = folder / f"{stem}_{clip}.htr"
    if htr.exists():
        frame = int(round((time - starts.get(clip, 0.0)) * fps))
        frames = int(read_htr(htr).num_frames)
        frame = min(frame, frames - 1)  # past a stack's last key the FBX holds it (Blender's wiggle_20 is there)
        posed = tmp_path / "posed.obj"
        assert main(["pose", "--obj", str(folder / f"{stem}.obj"), "--weights", str(folder / f"{stem}_weights.xml"),
                     "--htr", str(htr), "--frame", str(frame), "--out", str(posed)]) == 0
        mine = read_obj(posed, load_materials=False).positions
    else:  # a stack that holds the bind pose is dropped, with a note: the reference is then the mesh as bound
        assert any("holds the bind pose" in note and f"_{clip}_" in re.sub(r"\W+", "_", note) for note in notes), notes
        mine = read_obj(folder / f"{stem}.obj", load_materials=False).positions
    expected, ordered, tolerance = reference_in_engine_space(fbx_dir / f"{reference}.obj", conversion)
    height = float(np.ptp(expected, axis=0).max())
    if ordered:
        assert mine.shape == expected.shape
        error = float(np.abs(mine - expected).max())
    else:  # the tool wrote its vertices in another order: match by position, both ways
        from scipy.spatial import cKDTree
        error = max(float(cKDTree(expected).query(mine)[0].max()), float(cKDTree(mine).query(expected)[0].max()))
    return error, height


def test_the_half_skinned_plane_keeps_its_unweighted_vertices(converted):
    folder, _, _, _ = converted["blender_293_half_skinned_7400_binary"]
    from engine.formats.weights import read_weights
    weights = read_weights(folder / "blender_293_half_skinned_7400_binary_weights.xml")
    assert len(weights.points) == 4 and len(np.unique(np.concatenate([j.indices for j in weights.joints]))) == 2


@pytest.mark.slow
def test_every_fuzzed_fbx_is_one_line_naming_it(fbx_dir):
    files = sorted((fbx_dir / "fuzz").glob("*.fbx"))
    assert len(files) > 50
    script = ("import sys\nfrom engine.cli import main\nfor f in sys.argv[1:]:\n"
              "    print(f, main(['info', f]), flush=True)\n")
    run = subprocess.run([sys.executable, "-c", script, *map(str, files)], capture_output=True, text=True, cwd=ROOT,
                         timeout=900)
    assert run.returncode == 0, run.stderr[-2000:]
    codes = [line.rsplit(" ", 1)[1] for line in run.stdout.splitlines()]
    errors = [line for line in run.stderr.splitlines() if line.startswith("error:")]
    assert codes == ["1"] * len(files)
    assert len(errors) == len(files) and all(f.name in e for f, e in zip(files, errors, strict=True))
    assert all("FBX" in e for e in errors)  # answered by the FBX reader, not misread as another format
    assert "Traceback" not in run.stderr


def test_info_summarises_fbx_and_gltf(fbx_dir, capsys):
    import json
    assert main(["info", "--json", str(fbx_dir / "maya_kenney_character_7700_binary.fbx")]) == 0
    fbx = json.loads(capsys.readouterr().out)
    assert fbx["materials"] == ["skin"]
    assert (fbx["kind"], fbx["vertices"], fbx["skins"], fbx["joints"]) == ("FBX", 804, 1, 45)
    assert fbx["stacks"] == {"Take 001": pytest.approx(20 / 24, abs=1e-3)}
    assert main(["info", "--json", str(fbx_dir / "blender_279_sausage_6100_ascii.fbx")]) == 0
    assert set(json.loads(capsys.readouterr().out)["stacks"]) == {"Default Take", "Base", "Spin", "Wiggle"}


@pytest.mark.slow
def test_the_demo_plays_an_fbx_and_refuses_clips_of_a_rig_it_cannot_match(fbx_dir, tmp_path):
    from PIL import Image
    images = []
    for extra in ([], ["--no-mesh"]):  # the character, and the same view without its mesh
        shot = tmp_path / f"kenney{len(images)}.png"
        run = subprocess.run([sys.executable, "-m", "game", "--headless", "--fbx",
                              str(fbx_dir / "maya_kenney_character_7700_binary.fbx"), "--frames", "8", "--size",
                              "200x200", "--screenshot", str(shot), *extra], capture_output=True, text=True, cwd=ROOT,
                             timeout=300)
        assert run.returncode == 0, run.stderr
        images.append(np.asarray(Image.open(shot).convert("RGB")).astype(int))
    assert (np.abs(images[0] - images[1]).sum(axis=2) > 30).mean() > 0.05  # the mesh is drawn, opaque
    run = subprocess.run([sys.executable, "-m", "game", "--headless", "--fbx",
                          str(fbx_dir / "maya_kenney_character_7700_binary.fbx"), "--anim",
                          str(fbx_dir / "blender_279_sausage_7400_binary.fbx")], capture_output=True, text=True,
                         cwd=ROOT, timeout=300)
    assert run.returncode == 1
    line = run.stderr.strip().splitlines()[-1]
    assert "blender_279_sausage_7400_binary.fbx" in line and "no joint of the clip's rig (Bottom, Middle, Top)" in line
    assert "matches one of the target's (LeftFootCtrl," in line


def test_an_animation_only_file_converts_to_its_clips_and_plays_on_its_character(fbx_dir, tmp_path):
    """The sausage's own clips, taken from it as if from an animation-only download, play on it again."""
    out = tmp_path / "anim"
    assert main(["convert", str(fbx_dir / "maya_game_sausage_7500_binary_combined.fbx"), "--out", str(out),
                 "--clip", "spin", "--fps", "24"]) == 0
    assert (out / "maya_game_sausage_7500_binary_combined_spin.htr").exists()
    run = subprocess.run([sys.executable, "-m", "game", "--headless", "--fbx",
                          str(fbx_dir / "maya_game_sausage_7500_binary_combined.fbx"), "--anim",
                          str(fbx_dir / "maya_game_sausage_7500_binary_combined.fbx"), "--clip", "spin", "--frames", "2"],
                         capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert run.returncode == 0, run.stderr


@pytest.fixture
def edited(fbx_dir, tmp_path):
    """Two FBX files edited from the shared ASCII sausage: two skinned meshes in two materials, and its
    animation alone (see tests/fbx_edit.py)."""
    from tests.fbx_edit import animation_only, two_skins_two_materials
    source = (fbx_dir / "blender_279_sausage_6100_ascii.fbx").read_text()
    two, anim = tmp_path / "two.fbx", tmp_path / "anim.fbx"
    two.write_text(two_skins_two_materials(source))
    anim.write_text(animation_only(source))
    return two, anim


def test_two_skinned_meshes_merge_into_one_obj_with_a_group_per_material(edited, tmp_path):
    two, _ = edited
    out = tmp_path / "out"
    assert main(["convert", str(two), "--out", str(out), "--fps", "24"]) == 0
    mesh = read_obj(out / "two.obj")
    assert mesh.vertex_count == 2 * 290 and [n for n, _ in mesh.material_ranges] == ["two_unnamed", "two_red"]
    assert mesh.materials["two_red"].diffuse == pytest.approx((0.9, 0.1, 0.1))
    assert all(m.opacity == 1.0 for m in mesh.materials.values())  # FBX transparency conventions: opaque
    # both pieces skin as the FBX's own clusters say: sum of w · W_bone(t) · geometry_to_bone · v (normalised)
    from engine.convert.fbx_scene import load_fbx
    scene = load_fbx(two, 24)
    for clip in ("Spin", "Wiggle"):
        posed = tmp_path / f"{clip}.obj"
        assert main(["pose", "--obj", str(out / "two.obj"), "--weights", str(out / "two_weights.xml"), "--htr",
                     str(out / f"two_{clip}.htr"), "--frame", "10", "--out", str(posed)]) == 0
        mine = read_obj(posed, load_materials=False).positions
        world = next(st for st in scene.stacks if st.name == clip).world[10]
        expected = []
        for piece in scene.meshes:
            total, weight = np.zeros((len(piece.positions), 3)), np.zeros(len(piece.positions))
            for c in piece.clusters:
                m = world[c.bone] @ c.geometry_to_bone
                total[c.vertices] += c.weights[:, None] * (piece.positions[c.vertices] @ m[:3, :3].T + m[:3, 3])
                weight[c.vertices] += c.weights
            expected.append(total / weight[:, None] * 100.0)
        expected = np.vstack(expected)
        assert np.abs(mine - expected).max() < 1e-4 * np.ptp(expected, axis=0).max()
    shot = tmp_path / "two.png"
    run = subprocess.run([sys.executable, "-m", "game", "--headless", "--fbx", str(two), "--size", "240x240",
                          "--screenshot", str(shot)], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert run.returncode == 0, run.stderr
    from PIL import Image
    image = np.asarray(Image.open(shot).convert("RGB")).astype(int)
    red = (image[..., 0] > 2 * image[..., 1] + 20) & (image[..., 0] > 2 * image[..., 2] + 20)
    # the first copy, in its own grey (Kd 0.64, shaded): neutral and darker than the background (128) and its grid (107)
    grey = (np.abs(image[..., 0] - image[..., 2]) < 8) & (image[..., 0] < 100)
    assert red.mean() > 0.01 and grey.mean() > 0.01


def test_an_animation_only_file_gives_its_clips_to_a_character_by_joint_name(edited, tmp_path):
    two, anim = edited
    out = tmp_path / "anim"
    assert main(["convert", str(anim), "--out", str(out), "--fps", "24"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["anim_Default_Take.htr", "anim_Spin.htr", "anim_Wiggle.htr"]
    import argparse

    from engine.convert.fbx import load_fbx_character
    from game.viewer_setup import add_clips, extra_clips
    character = load_fbx_character(two)
    own = len(character.clips)
    add_clips(character, extra_clips(argparse.Namespace(htr=None, anim=[anim]), character.skeleton.names))
    names = [c.name for c in character.clips]
    assert "anim_Spin" in names and len(names) == own + 3
    worlds = []
    for name in ("Spin", "anim_Spin"):  # the same clip, from the character's file and from the animation alone
        character.animator.set_clip(names.index(name))
        character.animator.seek(12)
        worlds.append(character.joint_world_matrices().copy())
    assert np.abs(worlds[0] - worlds[1]).max() < 1e-6


if __name__ == "__main__":  # the agreement figures the README and docs/converting.md quote: python -m tests.test_fbx
    import contextlib
    import io
    import tempfile
    from pathlib import Path
    if not (FBX / "README.md").exists():
        sys.exit(f"no FBX test files at {FBX} (set SKINNING_SHARED)")
    with tempfile.TemporaryDirectory() as scratch:
        made = Path(scratch)
        converted = convert_all(FBX, lambda stem: made / stem)
        print("| FBX file | stack | the tool's own mesh | largest distance / height |\n| --- | --- | --- | --- |")
        worst = 0.0
        for r in REFERENCES:
            values, uneven = values_of(r), hasattr(r, "values")
            with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):  # (pose's lines)
                error, height = pose_error(converted, FBX, made, *values)
            worst = worst if uneven else max(worst, error / height)
            note = " (uneven joint scale: not carried by the HTR, said by convert)" if uneven else ""
            print(f"| {values[0]} | {values[1]} | {values[2]} | {error / height:.1e}{note} |")
        print(f"\n{sum(not hasattr(r, 'values') for r in REFERENCES)} meshes within {worst:.1e} of their height")
