"""The viewer as people use it: overlays that fit any window, a tree panel, framing, skeletons alone, small keys."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from engine.animation.clip import AnimationClip, Skeleton
from engine.maths import compose
from engine.skinning import SkinnedGameObject
from game.viewer_overlay import overlaps, panel_lines, tree_order
from game.window import next_speed
from tests.conftest import ASSETS, LAB, ROOT
from tests.test_render import render


def walker_43() -> SkinnedGameObject:
    """A glTF-like walker: 43 joints with long names, two legs whose joints interleave in file order."""
    names, parents, offsets = ["Armature_root", "hips_joint"], [-1, 0], [(0, 0, 0), (0, 95, 0)]
    names.append("pelvis_helper")
    parents.append(1)
    offsets.append((0, -3, 0))
    for k in range(1, 6):  # legs: L and R interleaved, as some exporters write them
        for side, sx in (("L", 1), ("R", -1)):
            names.append(f"leg_joint_{side}_{k}")
            parents.append(1 if k == 1 else names.index(f"leg_joint_{side}_{k - 1}"))
            offsets.append((sx * 9 if k == 1 else 0, -18, 0))
    spine = 1
    for k in range(1, 6):
        names.append(f"spine_joint_{k}")
        parents.append(spine)
        offsets.append((0, 10, 0))
        spine = len(names) - 1
    for side, sx in (("L", 1), ("R", -1)):
        for k in range(1, 12):
            names.append(f"arm_joint_{side}_{k}")
            parents.append(spine if k == 1 else len(names) - 2)
            offsets.append((sx * 8, 0, 0))
    names += ["neck_joint_1", "head_joint_1", "head_end"]
    parents += [spine, len(names) - 3, len(names) - 2]
    offsets += [(0, 8, 0), (0, 8, 0), (0, 15, 0)]
    assert len(names) == 43
    t = np.array(offsets, float)
    skeleton = Skeleton(names, np.array(parents), compose(t, np.tile([0, 0, 0, 1.0], (43, 1)), 1.0))
    frames = 30
    rotations = np.tile([0, 0, 0, 1.0], (frames, 43, 1))
    angle = np.sin(np.linspace(0, 2 * np.pi, frames, endpoint=False)) * 0.4
    rotations[:, 3] = np.stack([np.sin(angle / 2), 0 * angle, 0 * angle, np.cos(angle / 2)], 1)
    clip = AnimationClip("walk", 30.0, np.tile(t, (frames, 1, 1)), rotations, np.ones((frames, 43)), names)
    return SkinnedGameObject.from_skeleton(skeleton, [clip], "walker")


def test_the_panel_is_a_tree_each_joint_under_its_parent():
    c = walker_43()
    order = tree_order(c.skeleton.parents)
    names = [c.skeleton.names[j] for j, _ in order]
    # the left leg's chain is listed whole before the right leg's starts
    left = [names.index(f"leg_joint_L_{k}") for k in range(1, 6)]
    assert left == list(range(left[0], left[0] + 5)) and names.index("leg_joint_R_1") == left[-1] + 1
    depths = dict(order)
    assert all(depths[j] == depths[p] + 1 for j, p in enumerate(c.skeleton.parents) if p >= 0)
    lines = panel_lines(c.skeleton.names, c.skeleton.parents, selected=40, rows=12)
    assert len(lines) <= 12 and any(line.startswith("> ") for line in lines) and "above" in lines[0]


def test_speed_steps_pass_through_one():
    speed = 1.0
    for _ in range(3):
        speed = next_speed(speed, +1)
    for _ in range(3):
        speed = next_speed(speed, -1)
    assert speed == 1.0 and next_speed(8.0, +1) == 8.0 and next_speed(0.05, -1) == 0.05


@pytest.mark.render
@pytest.mark.parametrize("size", [(400, 300), (1280, 720), (1000, 350), (350, 700)])
def test_overlays_never_overlap_and_stay_inside_the_window(size, tmp_path):
    from engine.rendering.character_view import ViewOptions
    from engine.rendering.context import headless_context
    from game.viewer_overlay import ViewerOverlay
    window = headless_context()
    try:
        c = walker_43()
        options = ViewOptions(bones=True, selected=40)
        overlay = ViewerOverlay(c, options)
        hud = ("walk  frame 12/30  t 0.40s  speed 1.00\nfps 60  skinning 0.31 ms (tree)  vertices 258  joints 43"
               "   H: help")
        for help_shown in (False, True):
            overlay.show_help = help_shown
            overlay.layout(*size, hud)
            rects = overlay.rects()
            assert "hud" in rects
            for name, (x0, y0, x1, y1) in rects.items():
                assert 0 <= x0 and x1 <= size[0] and 0 <= y0 and y1 <= size[1], (name, rects[name], size)
            names = list(rects)
            for i, a in enumerate(names):
                for b in names[i + 1:]:
                    assert not overlaps(rects[a], rects[b]), (a, b, rects)
        overlay.show_help = False
        overlay.layout(*size, hud)
        assert "panel" in overlay.rects() and "arm_joint_R_5" in overlay.panel.text  # the selection is in view
    finally:
        window.close()


GREY = np.array([128, 128, 128])


@pytest.mark.render
def test_the_wave_framed_keeps_the_whole_character_in_every_frame(tmp_path):
    gif = tmp_path / "wave.gif"
    run = subprocess.run([sys.executable, "-m", "game", "view", "--headless", "--clip", "wave", "--frames", "90",
                          "--size", "240x180", "--record", str(gif)], capture_output=True, text=True,
                         cwd=ROOT, timeout=300)
    assert run.returncode == 0, run.stderr
    with Image.open(gif) as animation:
        for k in range(animation.n_frames):
            animation.seek(k)
            image = np.asarray(animation.convert("RGB")).astype(int)
            border = np.concatenate([image[0], image[-1], image[:, 0], image[:, -1]])
            # the textured character is coloured or dark; the background and its grid are neutral greys 100 to 130
            body = (border.max(axis=1) - border.min(axis=1) > 25) | (border.max(axis=1) < 95)
            assert not body.any(), f"frame {k} touches the edge"


@pytest.mark.render
@pytest.mark.slow
def test_b_alone_draws_the_joints_over_the_mesh_and_x_alone_shows_them_through_it(tmp_path):
    common = ["--clip", "idle", "--size", "240x240", "--no-texture"]
    plain, bones, xray = (render(tmp_path, n, *common, *extra) for n, extra in
                          (("plain", []), ("bones", ["--bones"]), ("xray", ["--xray"])))
    white = [int(((im > 240).all(axis=2)).sum()) for im in (plain, bones, xray)]
    assert white[0] < 5 and white[1] > 100 and white[2] > 100, white
    assert np.abs(xray - bones).sum(axis=2).mean() > 1  # x-ray also changes the mesh (see-through)


@pytest.mark.render
@pytest.mark.parametrize("htr", ["sample", pytest.param("lab", marks=pytest.mark.slow)])
def test_an_htr_alone_shows_its_skeleton_moving(tmp_path, htr):
    if htr == "lab" and not (LAB / "jab.HTR").exists():
        pytest.skip("../shared/lab is not here")
    path = ASSETS / "guy_jab.htr" if htr == "sample" else LAB / "jab.HTR"
    a = render(tmp_path, "a", "--htr", str(path), "--frames", "1", "--size", "240x240")
    b = render(tmp_path, "b", "--htr", str(path), "--frames", "20", "--size", "240x240")
    assert ((a > 240).all(axis=2)).sum() > 50  # bones and joints
    assert (np.abs(a - b).sum(axis=2) > 60).sum() > 20  # and they move


def test_a_right_drag_pans_the_scene_with_the_cursor():
    from engine.rendering.camera import OrbitCamera
    camera = OrbitCamera(aspect=4 / 3)
    point = camera.target.copy()

    def pixel(p):
        clip = camera.view_projection() @ np.append(p, 1.0)
        return (clip[0] / clip[3] + 1) / 2 * 800, (1 - clip[1] / clip[3]) / 2 * 600
    before = pixel(point)
    camera.pan(-40, -25, 600)  # the cursor moved 40 px right and 25 px up (pyglet's y is up)
    after = pixel(point)
    assert after[0] - before[0] == pytest.approx(40, abs=0.5) and before[1] - after[1] == pytest.approx(25, abs=0.5)


def test_long_name_lists_say_how_many_more_and_no_empty_weight_warning(tmp_path):
    import warnings

    from engine.skinning.binding import SkinBinding
    from engine.skinning.validation import listed
    from tests.conftest import two_joint_rig
    assert listed([f"j{k}" for k in range(11)]) == "j0, j1, j2, j3, j4, j5, j6, j7, … (3 more)"
    assert listed(["a", "b"]) == "a, b"
    mesh, weights, htr = two_joint_rig()
    from engine.animation.clip import Skeleton
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        SkinBinding.build(mesh, weights, Skeleton.from_htr(htr))
    assert not caught  # weights that sum to 1 everywhere: nothing to say, not "0 vertices have ..."


@pytest.mark.render
def test_a_clip_named_exactly_is_chosen_before_one_whose_name_ends_so(tmp_path, capsys):
    """``--clip jab`` beside the sample's own ``guy_jab`` plays the clip called ``jab`` (one given with ``--htr``);
    ``--clip wave`` still finds ``guy_wave`` by its ending."""
    import shutil

    from game.app import main as game
    own = sorted(ASSETS.glob("guy_*.htr"))
    shutil.copy(ASSETS / "guy_walk.htr", tmp_path / "jab.htr")
    files = ["--obj", str(ASSETS / "guy.obj"), "--weights", str(ASSETS / "guy_weights.xml"),
             *[a for h in [*own, tmp_path / "jab.htr"] for a in ("--htr", str(h))]]
    for clip, played in (("jab", "of jab)"), ("wave", "of guy_wave)")):
        assert game(["view", "--headless", *files, "--clip", clip, "--frames", "2", "--size", "64x64",
                     "--screenshot", str(tmp_path / "shot.png")]) == 0
        assert played in capsys.readouterr().out
