"""Real renders through pyglet's headless EGL mode (Mesa llvmpipe), checked on their pixels."""

import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from tests.conftest import ROOT

pytestmark = pytest.mark.render
GREY = np.array([128, 128, 128])


def render(tmp_path, name, *args):
    out = tmp_path / f"{name}.png"
    run = subprocess.run([sys.executable, "-m", "game", "view", "--headless", "--screenshot", str(out), *args],
                         capture_output=True, text=True, cwd=ROOT, timeout=300)
    if run.returncode != 0 and "cannot create a headless OpenGL context" in run.stderr:
        pytest.skip(run.stderr.strip())
    assert run.returncode == 0, run.stderr
    return np.asarray(Image.open(out).convert("RGB")).astype(int)


@pytest.fixture(scope="module")
def shots(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("shots")
    common = ["--size", "320x240", "--camera-yaw", "20"]
    return {
        "front": render(tmp, "front", *common),
        "plain": render(tmp, "plain", *common, "--no-texture"),
        "walk_a": render(tmp, "walk_a", *common, "--clip", "walk", "--frames", "1"),
        "walk_b": render(tmp, "walk_b", *common, "--clip", "walk", "--frames", "9"),
        "xray": render(tmp, "xray", *common, "--no-texture", "--xray"),
        "wide": render(tmp, "wide", "--size", "200x120", "--camera-yaw", "90"),
        "walk_b_gpu": render(tmp, "walk_b_gpu", *common, "--clip", "walk", "--frames", "9", "--gpu", "--debug-gl"),
    }


def silhouette(image):
    """Pixels that are neither the background grey nor the (darker grey) grid lines."""
    return np.abs(image - GREY).sum(axis=2) > 40


def test_requested_size_and_lab_grey_background(shots):
    assert shots["front"].shape == (240, 320, 3)
    assert shots["wide"].shape == (120, 200, 3)
    top_left = shots["front"][:10, :10].reshape(-1, 3)
    assert (np.abs(top_left - GREY) <= 2).all()


def test_the_character_covers_a_plausible_share(shots):
    share = silhouette(shots["front"]).mean()
    assert 0.04 < share < 0.5, share


def test_two_walk_frames_differ_where_the_legs_are(shots):
    diff = np.abs(shots["walk_a"] - shots["walk_b"]).sum(axis=2) > 30
    assert diff.sum() > 200
    legs = diff[120:].sum()  # the lower half of the picture holds the legs
    assert legs > diff[:60].sum()


def test_texture_toggle_changes_the_colours(shots):
    def shirt_red(im):
        return ((im[..., 0] > im[..., 1] + 60) & (im[..., 0] > im[..., 2] + 60)).sum()

    def trousers_blue(im):
        return (im[..., 2] > im[..., 0] + 40).sum()

    assert shirt_red(shots["front"]) > 300 and trousers_blue(shots["front"]) > 300
    assert shirt_red(shots["plain"]) == 0 and trousers_blue(shots["plain"]) == 0


def test_xray_shows_the_joint_colour_in_front_of_the_mesh(shots):
    white = (shots["xray"] >= 250).all(axis=2)
    assert white.sum() > 100
    plain_white = (shots["plain"] >= 250).all(axis=2)
    assert plain_white.sum() < 5
    # the joints are drawn where the mesh is: most white pixels sit inside the untextured silhouette
    assert (white & silhouette(shots["plain"])).sum() > 0.6 * white.sum()


def test_gpu_skinning_draws_what_the_cpu_path_draws(shots):
    diff = np.abs(shots["walk_b_gpu"] - shots["walk_b"]).sum(axis=2)
    assert (diff > 30).mean() < 0.002  # a few edge pixels at most
    assert silhouette(shots["walk_b_gpu"]).mean() > 0.04


def test_windowed_mode_without_a_display_says_so(tmp_path):
    env = {k: v for k, v in __import__("os").environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    run = subprocess.run([sys.executable, "-m", "game"], capture_output=True, text=True, cwd=ROOT, env=env,
                         timeout=120)
    assert run.returncode == 1
    assert "no display" in run.stderr and "Traceback" not in run.stderr
    assert len(run.stderr.strip().splitlines()) == 1




def test_a_missing_texture_warns_and_draws_untextured(tmp_path):
    out = tmp_path / "untextured.png"
    run = subprocess.run([sys.executable, "-m", "game", "--headless", "--texture", str(tmp_path / "nope.png"),
                          "--size", "160x120", "--screenshot", str(out)], capture_output=True, text=True, cwd=ROOT,
                         timeout=300)
    assert run.returncode == 0, run.stderr
    assert f"texture {tmp_path / 'nope.png'} not found; drawing untextured" in run.stderr
    image = np.asarray(Image.open(out).convert("RGB")).astype(int)
    red = (image[..., 0] > image[..., 1] + 60).sum()
    assert red == 0 and silhouette(image).mean() > 0.03


def test_a_gltf_loads_straight_into_the_demo(tmp_path):
    from tests.gltf_builder import bar_rig
    model = bar_rig(tmp_path / "bar.glb")
    out = tmp_path / "bar.png"
    run = subprocess.run([sys.executable, "-m", "game", "--headless", "--gltf", str(model), "--clip", "cubic",
                          "--frames", "10", "--size", "160x120", "--screenshot", str(out)],
                         capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert run.returncode == 0, run.stderr
    assert silhouette(np.asarray(Image.open(out).convert("RGB")).astype(int)).mean() > 0.01
