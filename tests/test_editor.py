"""The animation editor: keys over a clip, undo bit for bit, IK that keeps bone lengths, saved HTR and glTF
that play back the keyed poses, scripted edits from the command line."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from engine.animation.clip import AnimationClip
from engine.editing import Editor, parse_edits, run_edits
from engine.errors import EngineError
from engine.maths import quat_multiply
from engine.skinning.sample import load_sample
from tests.conftest import ROOT


@pytest.fixture
def editor():
    return Editor(load_sample())


def angle(a: np.ndarray, b: np.ndarray) -> float:
    """Degrees between two unit quaternions."""
    return float(np.degrees(2 * np.arccos(np.clip(abs(np.dot(a, b)), 0, 1))))


def test_a_scripted_edit_saved_as_htr_and_read_back_poses_every_joint_at_the_keys_and_slerps_between(editor, tmp_path):
    out = tmp_path / "out.htr"
    run_edits(editor, parse_edits(f"select LeftForeArm; rotate x 30; key; frame 20; rotate x -50; key; "
                                  f"select RightUpLeg Spine; rotate z 15; key; save {out}"))
    skeleton, clip = AnimationClip.load(out)
    clip = clip.reordered(editor.skeleton.names)
    baked = editor.baked()
    assert clip.num_frames == baked.num_frames == 60
    for frame in (0, 20):  # at the keys: every joint, as posed
        editor.set_frame(frame)
        pose = editor.character.pose
        np.testing.assert_allclose(np.abs(np.sum(clip.rotations[frame] * pose.rotations, axis=1)), 1.0, atol=1e-6)
        np.testing.assert_allclose(clip.translations[frame], pose.translations, atol=1e-6)
    forearm = editor.skeleton.index("LeftForeArm")
    at_0, at_20 = clip.rotations[0, forearm], clip.rotations[20, forearm]
    assert angle(at_0, at_20) == pytest.approx(50.0, abs=1e-5)
    for frame in (5, 10, 15):  # between them: the slerp, a fraction of the turn in proportion
        assert angle(at_0, clip.rotations[frame, forearm]) == pytest.approx(50.0 * frame / 20, abs=1e-5)
    assert np.allclose(clip.rotations[40, forearm], at_20)  # after the last key it holds


def test_editing_on_top_of_a_clip_keeps_its_frames_and_the_edits_are_offsets():
    character = load_sample()
    walk = next(c for c in character.clips if c.name.endswith("walk"))
    editor = Editor(character, walk)
    run_edits(editor, parse_edits("select Head; rotate y 40; key; frame 10; key"))
    baked = editor.baked().reordered(editor.skeleton.names)
    base = walk.reordered(editor.skeleton.names)
    head = editor.skeleton.index("Head")
    others = [j for j in range(len(editor.skeleton)) if j != head]
    assert np.array_equal(baked.rotations[:, others], base.rotations[:, others])  # every other joint: the walk
    turn = np.array([0.0, np.sin(np.radians(20)), 0.0, np.cos(np.radians(20))])
    for frame in range(base.num_frames):  # the head: the walk's head turned 40° about its own y, at every frame
        expected = quat_multiply(base.rotations[frame, head], turn)
        assert angle(baked.rotations[frame, head], expected) < 1e-5


def test_a_new_clip_starts_from_the_bind_pose(editor):
    np.testing.assert_allclose(editor.world(), editor.skeleton.bind_world, atol=1e-9)


def test_undo_after_any_sequence_restores_the_pose_bit_for_bit(editor, tmp_path):
    rng = np.random.default_rng(5)
    names = editor.skeleton.names
    commands = ["select LeftArm"]
    for _ in range(40):
        kind = rng.integers(7)
        commands.append([f"select {names[rng.integers(len(names))]}", f"rotate {'xyz'[rng.integers(3)]} "
                         f"{rng.uniform(-90, 90):.3f} {'local' if rng.random() < 0.5 else 'world'}", "key",
                         f"frame {rng.integers(60)}", "delete-key", f"move {rng.uniform(-5, 5):.2f} 0 1",
                         f"ik LeftHand to {rng.uniform(20, 80):.1f} {rng.uniform(90, 150):.1f} 20"][kind])
    poses = [editor.character.pose.trs.copy()]
    for command in commands:
        run_edits(editor, parse_edits(command))
        poses.append(editor.character.pose.trs.copy())
    keys_before, _ = editor.keyed.snapshot()  # (the joints' keys, the morph targets')
    for expected in reversed(poses[:-1]):
        assert editor.undo()
        assert np.array_equal(editor.character.pose.trs, expected)
    assert not editor.undo() and not editor.keyed.keys
    for expected in poses[1:]:
        assert editor.redo()
        assert np.array_equal(editor.character.pose.trs, expected)
    assert editor.keyed.key_frames() == sorted({f for frames in keys_before.values() for f in frames})


def bone_lengths(world: np.ndarray, chain: list[int]) -> np.ndarray:
    return np.linalg.norm(np.diff(world[chain, :3, 3], axis=0), axis=1)


def test_ik_reaches_a_reachable_target_and_stretches_toward_an_unreachable_one_keeping_bone_lengths(editor):
    s = editor.skeleton
    arm = [s.index(n) for n in ("LeftArm", "LeftForeArm", "LeftHand")]
    lengths = bone_lengths(editor.world(), arm)
    left = editor.ik("LeftHand", np.array([50.0, 110.0, 25.0]))
    assert left < 0.1
    np.testing.assert_allclose(bone_lengths(editor.world(), arm), lengths, atol=1e-6)
    far = np.array([250.0, 300.0, 200.0])
    editor.ik("LeftHand", far)
    world = editor.world()
    np.testing.assert_allclose(bone_lengths(world, arm), lengths, atol=1e-6)
    direction = (far - world[arm[0], :3, 3]) / np.linalg.norm(far - world[arm[0], :3, 3])
    for joint in arm[1:]:  # the chain straight, pointing at it
        along = (world[joint, :3, 3] - world[arm[0], :3, 3]) / np.linalg.norm(world[joint, :3, 3] - world[arm[0], :3, 3])
        assert np.degrees(np.arccos(np.clip(along @ direction, -1, 1))) < 0.01


def test_ccd_solves_a_longer_chain_and_keeps_its_bone_lengths(editor):
    s = editor.skeleton
    chain = [s.index(n) for n in ("LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand", "LeftHandEnd")]
    lengths = bone_lengths(editor.world(), chain)
    left = editor.ik("LeftHandEnd", np.array([40.0, 100.0, 40.0]), chain=4)
    assert left < 0.1
    np.testing.assert_allclose(bone_lengths(editor.world(), chain), lengths, atol=1e-6)


def test_a_pinned_foot_stays_where_it_is_when_the_hips_move(editor):
    foot = editor.skeleton.index("LeftFoot")
    before = editor.world()[foot, :3, 3].copy()
    run_edits(editor, parse_edits("pin LeftFoot; move 0 -12 4"))
    assert np.linalg.norm(editor.world()[foot, :3, 3] - before) < 0.1
    right = editor.skeleton.index("RightFoot")
    assert editor.world()[right, 1, 3] == pytest.approx(editor.skeleton.bind_world[right, 1, 3] - 12, abs=1e-6)


def test_catmull_rom_keys_pass_through_their_poses_and_curve_between(editor):
    run_edits(editor, parse_edits("select LeftForeArm; key catmull-rom; frame 10; rotate x 40; key catmull-rom; "
                                  "frame 20; rotate x -70; key catmull-rom; frame 30; rotate y 50; key catmull-rom"))
    smooth = editor.baked()
    linear = Editor(load_sample())
    run_edits(linear, parse_edits("select LeftForeArm; key; frame 10; rotate x 40; key; frame 20; rotate x -70; key; "
                                  "frame 30; rotate y 50; key"))
    straight = linear.baked()
    j = editor.skeleton.index("LeftForeArm")
    for frame in (0, 10, 20, 30):
        assert angle(smooth.rotations[frame, j], straight.rotations[frame, j]) < 1e-6
    assert angle(smooth.rotations[15, j], straight.rotations[15, j]) > 0.5


def test_retime_moves_keys_and_delete_key_removes_them(editor):
    run_edits(editor, parse_edits("select Head; rotate y 30; key; frame 10; rotate y 30; key; retime 10 25"))
    assert editor.keyed.key_frames() == [0, 25]
    run_edits(editor, parse_edits("frame 25; delete-key"))
    assert editor.keyed.key_frames() == [0]


def test_saved_as_glb_the_clip_reads_back(editor, tmp_path):
    from engine.convert.gltf import load_gltf_character
    run_edits(editor, parse_edits(f"select LeftUpLeg; rotate x -45; key; frame 30; rotate x 60; key; "
                                  f"save {tmp_path / 'edited.glb'}"))
    character = load_gltf_character(tmp_path / "edited.glb")
    clip = next(c for c in character.clips if c.name == "edited").reordered(editor.skeleton.names)
    baked = editor.baked()
    np.testing.assert_allclose(np.abs(np.sum(clip.rotations * baked.rotations, axis=-1)), 1.0, atol=1e-5)


@pytest.mark.parametrize("script, message", [
    ("spin x 30", "command 1 'spin x 30': expected select JOINT"),
    ("select Nose", "command 1 'select Nose': no joint 'Nose' in the skeleton"),
    ("select Head; frame 99", "command 2 'frame 99': frame 99 is outside the clip (0 to 59, 0-based)"),
    ("rotate x 30", "command 1 'rotate x 30': no joint selected: select JOINT first"),
    ("select Head; rotate w 30", "expected an axis x, y or z, got 'w'"),
    ("ik Hips to 0 0 0", "Hips has fewer than 2 joints above it"),
    ("select Head; rotate x many", "expected a number, got 'many'"),
])
def test_a_bad_edit_is_one_line_naming_the_command(editor, script, message):
    with pytest.raises(EngineError, match=None) as caught:
        run_edits(editor, parse_edits(script))
    assert message in str(caught.value) and "\n" not in str(caught.value)


def test_game_edit_headless_runs_a_script_and_writes_the_clip(tmp_path):
    out = tmp_path / "walk_edited.htr"
    run = subprocess.run([sys.executable, "-m", "game", "edit", "--headless", "--clip", "walk", "--edit",
                          f"select LeftForeArm; rotate x 30; key; frame 20; rotate x -30; key; save {out}",
                          "--screenshot", str(tmp_path / "edit.png"), "--size", "200x150"],
                         capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert run.returncode == 0, run.stderr
    assert "keyed 1 joint at frame 20" in run.stdout and f"wrote {out}" in run.stdout
    _, clip = AnimationClip.load(out)
    assert clip.num_frames > 20
    bad = subprocess.run([sys.executable, "-m", "game", "edit", "--headless", "--edit", "select Nose"],
                         capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert bad.returncode == 1 and bad.stderr.strip().count("\n") == 0 and "no joint 'Nose'" in bad.stderr


IMGUI_HEADLESS = """
import os, sys
os.environ["PYOPENGL_PLATFORM"] = "egl"  # imgui-bundle's backend draws with PyOpenGL: on the EGL context
import pyglet
pyglet.options["headless"] = True
import numpy as np
from engine.rendering.context import headless_context
from engine.rendering.offscreen import Offscreen
window = headless_context()
from imgui_bundle import imgui
from imgui_bundle.python_backends.opengl_backend_programmable import ProgrammablePipelineRenderer
imgui.create_context()
imgui.get_io().display_size = (320, 200)
imgui.get_io().set_ini_filename(None)
renderer = ProgrammablePipelineRenderer()
target = Offscreen(320, 200)
for _ in range(2):
    target.bind()
    pyglet.gl.glClearColor(0.0, 0.0, 0.0, 1.0)
    pyglet.gl.glClear(pyglet.gl.GL_COLOR_BUFFER_BIT)
    imgui.new_frame()
    imgui.set_next_window_pos((10, 10))
    imgui.set_next_window_size((200, 100))
    imgui.begin("Joint")
    imgui.text("LeftForeArm")
    imgui.end()
    imgui.render()
    renderer.render(imgui.get_draw_data())
image = target.read().astype(int)
print(float((image.sum(axis=2) > 60)[10:110, 10:210].mean()), float((image.sum(axis=2) > 60)[120:, 220:].mean()))
"""


@pytest.mark.render
def test_imgui_bundle_draws_its_panels_headless_through_egl():
    run = subprocess.run([sys.executable, "-c", IMGUI_HEADLESS], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    inside, outside = (float(v) for v in run.stdout.split())
    assert inside > 0.9 and outside == 0.0  # the panel is drawn where it was put, and nothing else


def test_apply_replaces_the_clip_it_was_made_over_in_the_character():
    character = load_sample()
    walk = next(c for c in character.clips if c.name.endswith("walk"))
    editor = Editor(character, walk)
    count = len(character.data.clips)
    run_edits(editor, parse_edits("select Head; rotate y 40; key; apply; frame 5; rotate x 10; key; apply"))
    name = next(n for n, c in character.animator.clips.items() if c.name == walk.name)
    assert len(character.data.clips) == count and all(c is not walk for c in character.data.clips)
    np.testing.assert_allclose(character.animator.clips[name].rotations, editor.baked().reordered(
        character.skeleton.names).rotations)
    new = Editor(load_sample())  # a new clip joins the character's
    before = len(new.character.data.clips)
    run_edits(new, parse_edits("select Head; rotate y 20; key; apply"))
    assert len(new.character.data.clips) == before + 1


def test_pinning_a_joint_without_a_limb_above_it_changes_nothing_when_others_move(editor):
    run_edits(editor, parse_edits("pin Hips; pin Spine; select LeftArm; rotate z 30"))
    np.testing.assert_allclose(editor.world()[editor.skeleton.index("Spine")], editor.skeleton.bind_world[
        editor.skeleton.index("Spine")], atol=1e-9)


def test_an_ik_solve_selects_what_it_moved_so_that_key_keeps_the_arms_pose(editor, tmp_path):
    from engine.animation.fk import world_matrices
    out = tmp_path / "reach.htr"
    hand = editor.skeleton.index("RightHand")
    start = editor.world()[hand, :3, 3]
    target = start + np.array([10.0, 15.0, 12.0])
    run_edits(editor, parse_edits(f"select RightHand; ik RightHand to {target[0]:.3f} {target[1]:.3f} {target[2]:.3f}; "
                                  f"key; save {out}"))
    assert {"RightArm", "RightForeArm"} <= {editor.skeleton.names[j] for j in editor.selected}
    skeleton, clip = AnimationClip.load(out)
    frame = editor.frame
    local = clip.local_matrices(float(frame), loop=False)
    world = world_matrices(local, skeleton.parents)
    assert np.linalg.norm(world[skeleton.index("RightHand"), :3, 3] - target) < 0.1


def test_the_timeline_follows_playback_and_stopping_keeps_the_frame_it_reached(editor):
    editor.play(loop=True)
    seen = []
    for _ in range(12):
        editor.character.update(1 / 30)
        seen.append(editor.playing_frame())
    assert seen[-1] > seen[0] and len(set(seen)) > 5
    editor.stop()
    assert editor.frame == seen[-1]
