"""Bad input, round 3: names an HTR cannot hold, output paths that cannot be written, files from the
wild that are read with a warning, messages that name the right file, and the viewer's keys on files that lack a
texture or a mesh."""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import warnings

import numpy as np
import pytest

from engine.cli import main
from engine.formats.htr import parse_htr, read_htr, write_htr
from engine.formats.obj import read_obj
from tests.conftest import ASSETS, ROOT, SHARED
from tests.gltf_builder import bar_rig

WALK = ASSETS / "guy_walk.htr"
SAMPLE = ["--obj", str(ASSETS / "guy.obj"), "--weights", str(ASSETS / "guy_weights.xml")]


def run(module: str, *args: str, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", module, *args], capture_output=True, text=True, cwd=ROOT,
                          timeout=300, **kw)


# -- names, frame rates ---------------------------------------------------------------------------------------------
def test_joint_names_an_htr_cannot_hold_are_made_safe_unique_and_reported(tmp_path, capsys):
    import pygltflib
    model = bar_rig(tmp_path / "bar.glb")
    gltf = pygltflib.GLTF2().load(str(model))
    names = {"Root": "[Header]", "Mid": "left arm", "Tip": "a\tb", "SideA": "GLOBAL", "SideB": "[header]"}
    for node in gltf.nodes:
        node.name = names.get(node.name, node.name)
    gltf.save(str(tmp_path / "odd.glb"))
    assert main(["convert", str(tmp_path / "odd.glb"), "--out", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    assert "5 joint names an HTR cannot hold" in out and "'[Header]' → '_Header_'" in out and "'left arm' → 'left_arm'" in out
    for htr in (tmp_path / "out").glob("*.htr"):
        segments = read_htr(htr).segments
        assert len({s.lower() for s in segments}) == len(segments) == 5
    assert main(["pose", "--obj", str(tmp_path / "out" / "odd.obj"), "--weights", str(tmp_path / "out" / "odd_weights.xml"),
                 "--htr", str(tmp_path / "out" / "odd_cubic.htr"), "--frame", "4", "--out", str(tmp_path / "p.obj")]) == 0


def test_a_frame_rate_the_htr_cannot_hold_is_refused_before_any_work(tmp_path, capsys):
    with pytest.raises(SystemExit) as stop:
        main(["convert", str(bar_rig(tmp_path / "bar.glb")), "--out", str(tmp_path / "out"), "--fps", "1e-9"])
    assert stop.value.code == 1 and "--fps: must be at least 0.001 frames per second" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


# -- output paths -------------------------------------------------------------------------------------------------------
def test_a_folder_where_a_converted_file_goes_leaves_nothing_half_written(tmp_path):
    out = tmp_path / "out"
    (out / "bar.obj").mkdir(parents=True)
    convert = run("engine", "convert", str(bar_rig(tmp_path / "bar.glb")), "--out", str(out))
    assert convert.returncode == 1
    assert convert.stderr.strip() == f"error: {out / 'bar.obj'}: cannot write the file: it is a folder"
    assert sorted(p.name for p in out.iterdir()) == ["bar.obj"]  # nothing moved in beside it


def test_a_full_disk_while_pose_writes_leaves_no_file(tmp_path):
    def small_files():
        resource.setrlimit(resource.RLIMIT_FSIZE, (50_000, 50_000))
    pose = run("engine", "pose", *SAMPLE, "--htr", str(WALK), "--frame", "3", "--out", str(tmp_path / "p.obj"),
               preexec_fn=small_files)
    assert pose.returncode == 1
    *before, last = pose.stderr.strip().splitlines()
    assert last == f"error: {tmp_path / 'p.obj'}: cannot write the file (File too large)"
    assert all("numba cannot write its compile cache" in line for line in before)  # (a cold cache's write, said)
    assert list(tmp_path.iterdir()) == []  # no OBJ, no MTL, no temporary file


def test_a_compile_cache_that_cannot_be_written_is_one_warning_and_the_kernel_runs(tmp_path, monkeypatch):
    """A full disk while numba writes its cache used to fail the command (``error: [Errno 27] File too large``, no
    file named); now the kernel runs and the failed write is said once."""
    import errno
    import importlib.util

    from numba.core import caching

    from engine.compile_cache import tolerate_cache_write_failures
    tolerate_cache_write_failures()

    def full_disk(self, name, data):
        raise OSError(errno.EFBIG, "File too large")

    monkeypatch.setattr(caching.IndexDataCacheFile, "_save_data", full_disk)
    source = tmp_path / "fresh_kernels.py"
    source.write_text("from numba import njit\n\n@njit(cache=True)\ndef twice(x):\n    return 2 * x\n\n"
                      "@njit(cache=True)\ndef thrice(x):\n    return 3 * x\n")
    spec = importlib.util.spec_from_file_location("fresh_kernels", source)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    with pytest.warns(UserWarning, match="numba cannot write its compile cache \\(File too large\\)") as said:
        assert module.twice(21) == 42 and module.thrice(2) == 6
    assert len(said) == 1


def test_a_full_disk_while_convert_writes_names_the_users_folder_not_its_staging_one(tmp_path):
    def small_files():
        resource.setrlimit(resource.RLIMIT_FSIZE, (2_000, 2_000))
    out = tmp_path / "out"
    convert = run("engine", "convert", str(bar_rig(tmp_path / "bar.glb")), "--out", str(out), preexec_fn=small_files)
    assert convert.returncode == 1
    message = convert.stderr.strip()
    assert message.startswith(f"error: {out}/") and message.endswith("cannot write the file (File too large)"), message
    assert ".part" not in message and not out.exists()


def test_every_output_of_a_run_is_checked_before_anything_is_written(tmp_path):
    log = tmp_path / "frames.jsonl"
    game = run("game", "--headless", "--frames", "3", "--log", str(log), "--screenshot", "/proc/shot.png")
    assert game.returncode == 1 and not log.exists()
    assert game.stderr.strip() == "error: /proc/shot.png: cannot write the file (No such file or directory)"
    assert ".part" not in game.stderr and ".probe" not in game.stderr  # the user's path, not a temporary one
    convert = run("engine", "convert", str(bar_rig(tmp_path / "bar.glb")), "--out", "/proc/out")
    assert convert.returncode == 1 and convert.stderr.strip().startswith("error: /proc/out: cannot write")


def test_the_viewer_leaves_no_temporary_textures_behind(tmp_path):
    greenman = SHARED / "gltf" / "greenman.glb"
    if not greenman.exists():
        pytest.skip("no shared glTF")
    temp = tmp_path / "tmp"
    temp.mkdir()
    view = run("game", "view", "--headless", "--gltf", str(greenman), "--frames", "2", "--size", "64x64",
               env={**os.environ, "TMPDIR": str(temp)})
    assert view.returncode == 0, view.stderr
    assert not [p.name for p in temp.iterdir() if p.name.startswith("converted_textures_")]


# -- files read with a warning ------------------------------------------------------------------------------------------
def test_an_htr_whose_header_overcounts_its_frames_is_read_with_a_warning():
    text = WALK.read_text()
    frames = read_htr(WALK).num_frames
    with pytest.warns(UserWarning, match=f"NumFrames says {frames + 1}, but every segment holds {frames} frames"):
        htr = parse_htr(text.replace(f"NumFrames {frames}", f"NumFrames {frames + 1}"), "over.htr")
    assert htr.num_frames == frames


def test_text_after_end_of_file_is_ignored_with_a_warning(tmp_path):
    appended = WALK.read_text() + (ASSETS / "guy.obj").read_text()[:5000]
    with pytest.warns(UserWarning, match=r"text after \[EndOfFile\] \(from line \d+ on\) is not HTR; ignored"):
        htr = parse_htr(appended, "appended.htr")
    np.testing.assert_array_equal(htr.frames, read_htr(WALK).frames)


# -- messages -------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("order", ["foreign last", pytest.param("foreign first", marks=pytest.mark.slow)])
def test_a_clip_for_another_skeleton_is_named_whatever_the_order_of_the_flags(tmp_path, order):
    htr = read_htr(WALK)
    keep = [k for k, s in enumerate(htr.segments) if s not in ("LeftHandEnd", "RightHandEnd")]
    htr.segments = [htr.segments[k] for k in keep]
    htr.parents = [htr.parents[k] for k in keep]
    htr.base, htr.frames = htr.base[keep], htr.frames[keep]
    htr.header["NumSegments"] = str(len(keep))
    write_htr(htr, tmp_path / "foreign.htr")
    clips = [str(WALK), str(tmp_path / "foreign.htr")]
    if order == "foreign first":
        clips.reverse()
    view = run("game", "view", "--headless", *SAMPLE, "--htr", clips[0], "--htr", clips[1], "--frames", "1")
    assert view.returncode == 0, view.stderr  # the foreign clip is retargeted, and the line names its file
    assert f"warning: {tmp_path / 'foreign.htr'}: a clip for another rig (25 joints): retargeted: 25 of 27" in view.stderr
    alone = run("game", "view", "--headless", *SAMPLE, "--htr", str(tmp_path / "foreign.htr"), "--frames", "1")
    assert alone.returncode == 1 and alone.stderr.strip().startswith(
        f"error: {tmp_path / 'foreign.htr'}: this clip's skeleton lacks 2 of the 27 joints guy_weights.xml names "
        "(LeftHandEnd, RightHandEnd)")


def test_info_knows_images_mtl_files_and_draco_gltf(tmp_path, capsys):
    import json

    import pygltflib
    assert main(["info", "--json", str(ASSETS / "guy.png")]) == 0
    image = json.loads(capsys.readouterr().out)
    assert (image["kind"], image["format"], image["size"]) == ("image", "PNG", [512, 512])
    assert main(["info", "--json", str(ASSETS / "guy.mtl")]) == 0
    assert json.loads(capsys.readouterr().out)["materials"]["guy_skin"]["texture"].endswith("guy.png")
    gltf = pygltflib.GLTF2().load(str(bar_rig(tmp_path / "bar.glb")))
    gltf.extensionsRequired = gltf.extensionsUsed = ["KHR_draco_mesh_compression"]
    gltf.save(str(tmp_path / "draco.glb"))
    assert main(["info", "--json", str(tmp_path / "draco.glb")]) == 0
    draco = json.loads(capsys.readouterr().out)
    assert draco["vertices"] == 48 and draco["skins"] == 1 and "Draco mesh compression" in draco["unsupported"][0]
    assert main(["convert", str(tmp_path / "draco.glb"), "--out", str(tmp_path / "out")]) == 1
    assert "Draco mesh compression is not supported" in capsys.readouterr().err


def test_the_viewers_help_is_the_viewers(capsys):
    from game.app import main as game
    with pytest.raises(SystemExit):
        game(["view", "--help"])
    text = capsys.readouterr().out
    assert text.startswith("usage: python -m game view") and "--npcs" not in text and "--input" not in text
    assert "--bind-pose" in text and "--clip" in text


def test_the_quiet_test_run_still_says_where_the_lab_files_are():
    quiet = run("pytest", "-q", "-p", "no:cacheprovider", "tests/test_maths.py")
    assert quiet.returncode == 0
    assert quiet.stdout.strip().splitlines()[-2].startswith("lab files: ")


@pytest.mark.slow
def test_a_headless_run_says_what_its_frame_times_are(tmp_path):
    scene = run("game", "--headless", "--frames", "30", "--npcs", "2", "--size", "96x96")
    assert scene.returncode == 0, scene.stderr
    line = scene.stdout.strip().splitlines()[-1]
    assert line.startswith("30 frames, update ") and "1 drawn, in " in line and "(the first draw:" in line
    recorded = run("game", "--headless", "--frames", "4", "--npcs", "2", "--size", "96x96", "--record", str(tmp_path / "r.gif"))
    assert " 4 drawn, " in recorded.stdout and "ms each after the first" in recorded.stdout


def test_zero_checks_is_no_score(monkeypatch, tmp_path, capsys):
    from engine.course import skinning_grader
    assert main(["handout", "skinning", "--out", str(tmp_path / "lab")]) == 0
    monkeypatch.setattr(skinning_grader, "run_checks", lambda reference, student: [])
    assert main(["grade", str(tmp_path / "lab")]) == 1
    assert capsys.readouterr().err.strip() == f"error: {tmp_path / 'lab'}: no check ran, so there is no score"


# -- the viewer's keys ------------------------------------------------------------------------------------------------------
@pytest.fixture
def gl():
    from engine.rendering.context import headless_context
    window = headless_context()
    yield
    window.close()


def test_t_without_a_texture_says_so_and_b_never_empties_a_skeleton_view(gl, tmp_path):
    from types import SimpleNamespace

    from engine.animation.clip import AnimationClip
    from engine.formats.weights import read_weights
    from engine.rendering.character_view import CharacterView
    from engine.skinning import SkinnedGameObject
    from game.viewer_setup import change_clip, configure, toggle_joints, toggle_texture
    mesh = read_obj(ASSETS / "guy.obj")
    mesh.materials = {}  # an MTL without map_Kd, as an exporter writes it
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        plain = SkinnedGameObject.from_data(mesh, read_weights(ASSETS / "guy_weights.xml"), *AnimationClip.load(WALK)[:1],
                                            [AnimationClip.load(WALK)[1]])
    view = CharacterView(plain)
    assert toggle_texture(view) == "no texture (use --texture FILE)" and not view.options.texture
    skeleton, first = AnimationClip.load(ASSETS / "guy_idle.htr")
    walk = AnimationClip.load(WALK)[1]
    walk.translations = walk.translations + [0.0, 0.0, 400.0]  # a clip that stands 4 m away
    alone = SkinnedGameObject.from_skeleton(skeleton, [first, walk])
    view = CharacterView(alone)
    args = SimpleNamespace(htr=[WALK], obj=None, gltf=None, fbx=None, no_texture=False, bones=False, xray=False,
                           no_mesh=False, camera_yaw=None, camera_pitch=None, size=(100, 100), gpu=False, palette=False,
                           skinning=None, lab_playback=False, clip=None, distance=None, texture=None)
    configure(view, alone, args)
    toggle_joints(view)
    assert not view.options.bones and view.options.mesh  # the markers stay
    before = view.camera.target.copy()
    change_clip(view, alone, 1)
    assert np.linalg.norm(view.camera.target - before) > 100.0  # framed again on the clip that walked away


def test_convert_into_a_read_only_file_system_says_so(tmp_path):
    target = tmp_path / "ro"
    target.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=1m", "tmpfs", str(target)], capture_output=True)
    if mounted.returncode != 0:
        pytest.skip("cannot mount a read-only tmpfs here (needs root)")
    try:
        convert = run("engine", "convert", str(bar_rig(tmp_path / "bar.glb")), "--out", str(target))
        assert convert.returncode == 1
        assert convert.stderr.strip() == f"error: {target}: cannot write into this folder (Read-only file system)"
    finally:
        subprocess.run(["umount", str(target)], capture_output=True)
