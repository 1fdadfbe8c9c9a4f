"""The windowed viewer and game under Xvfb, driven by real key events from xdotool, checked on screen pixels.

Skipped when Xvfb or xdotool is missing (``.ci/run`` installs both). With no window manager, keys go to the
window under the pointer, so the pointer is parked on the window first.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time

import numpy as np
import pytest

from tests.conftest import ROOT

pytestmark = [pytest.mark.slow, pytest.mark.render,
              pytest.mark.skipif(not (shutil.which("Xvfb") and shutil.which("xdotool")), reason="needs Xvfb and xdotool")]
SIZE = (320, 240)


@pytest.fixture
def display():
    """A fresh Xvfb server on a display number it picks itself (``-displayfd``), so none is shared."""
    read, write = os.pipe()
    server = subprocess.Popen(["Xvfb", "-displayfd", str(write), "-screen", "0", "640x480x24", "-nolisten", "tcp"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, pass_fds=(write,))
    os.close(write)
    with os.fdopen(read) as pipe:
        number = pipe.readline().strip()
    if not number:
        server.kill()
        pytest.skip("Xvfb did not start")
    yield f":{number}"
    server.terminate()
    server.wait()


class Window:
    """A demo process on ``display`` and the keys and pixels of its window."""

    def __init__(self, display: str, *args: str):
        self.env = {**os.environ, "DISPLAY": display, "XDG_RUNTIME_DIR": os.environ.get("XDG_RUNTIME_DIR", "/tmp")}
        self.display = display
        self.process = subprocess.Popen([sys.executable, "-m", "game", *args, "--size", f"{SIZE[0]}x{SIZE[1]}"],
                                        cwd=ROOT, env=self.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                        text=True)
        found = self.xdotool("search", "--sync", "--onlyvisible", "--name", "skinning engine", timeout=120)
        self.id = found.split()[0]
        geometry = self.xdotool("getwindowgeometry", "--shell", self.id)
        values = dict(line.split("=") for line in geometry.split())
        self.x, self.y = int(values["X"]), int(values["Y"])
        self.xdotool("mousemove", str(self.x + SIZE[0] // 2), str(self.y + SIZE[1] - 5))
        time.sleep(1.5)  # the first frames compile the shaders

    def xdotool(self, *args: str, timeout: float = 30) -> str:
        run = subprocess.run(["xdotool", *args], env=self.env, capture_output=True, text=True, timeout=timeout)
        assert run.returncode == 0, run.stderr
        return run.stdout

    def key(self, name: str, hold: float = 0.0) -> None:
        if hold:
            self.xdotool("keydown", name)
            time.sleep(hold)
            self.xdotool("keyup", name)
        else:
            self.xdotool("key", name)
        time.sleep(0.5)

    def pixels(self) -> np.ndarray:
        from PIL import ImageGrab
        box = (self.x, self.y, self.x + SIZE[0], self.y + SIZE[1])
        return np.asarray(ImageGrab.grab(bbox=box, xdisplay=self.display).convert("RGB")).astype(int)

    def close(self) -> None:
        self.process.terminate()
        self.process.communicate(timeout=30)


def silhouette(image: np.ndarray) -> float:
    """The share of the window the character covers (what is not the lab's grey background or its grid)."""
    return float((np.abs(image - 128).sum(axis=2) > 45).mean())


def test_the_viewer_answers_w_b_and_tab(display):
    window = Window(display, "view", "--no-texture")
    try:
        start = window.pixels()
        window.key("w", hold=1.0)  # W moves the camera forward: the character grows
        closer = window.pixels()
        assert silhouette(closer) > 1.15 * silhouette(start), (silhouette(start), silhouette(closer))
        window.key("b")  # B alone: the joints drawn over the mesh
        bones = window.pixels()
        white = lambda im: int((im > 240).all(axis=2).sum())  # noqa: E731
        assert white(bones) > white(closer) + 50
        window.key("Tab")  # the selected joint: a large yellow point
        selected = window.pixels()
        yellow = (selected[..., 0] > 220) & (selected[..., 1] > 170) & (selected[..., 2] < 80)
        assert yellow.sum() > 40
    finally:
        window.close()


def test_the_game_walks_the_player_on_w(display):
    window = Window(display, "--npcs", "2", "--no-texture")
    try:
        start = window.pixels()
        window.key("w", hold=1.5)  # the player walks away from the camera, which follows: the ground scrolls
        moved = window.pixels()
        assert (np.abs(moved - start).sum(axis=2) > 40).mean() > 0.01
    finally:
        window.close()


def test_k_switches_the_viewer_to_dual_quaternions(display):
    window = Window(display, "view", "--no-texture", "--clip", "jab")
    try:
        window.key("space")  # paused in the jab: only K changes the picture now
        linear = window.pixels()
        window.key("k")
        body = (slice(0, SIZE[1] - 40), slice(0, SIZE[0]))  # above the HUD, whose fps figure moves on its own
        deadline = time.monotonic() + 120  # on a first run K waits for its kernels, compiled in the background
        while True:
            dq = window.pixels()
            changed = (np.abs(dq[body] - linear[body]).sum(axis=2) > 30).sum()
            if changed > 20 or time.monotonic() > deadline:
                break
            time.sleep(0.5)
        assert 20 < changed < 0.1 * silhouette(linear) * SIZE[0] * SIZE[1], changed  # near the joints, not the whole body
        window.key("k")
        again = window.pixels()
        assert (np.abs(again[body] - linear[body]).sum(axis=2) > 30).sum() < 5  # and back to the linear blend
    finally:
        window.close()


def test_in_the_game_a_drag_orbits_without_jabbing_a_click_jabs_and_j_then_e_plays_both(display, tmp_path):
    """Real pointer and key events: the log the window writes when Esc closes it says what played."""
    log = tmp_path / "window.jsonl"
    window = Window(display, "--npcs", "0", "--no-texture", "--log", str(log))
    try:
        cx, cy = window.x + SIZE[0] // 2, window.y + SIZE[1] // 2
        window.xdotool("mousemove", str(cx), str(cy))
        window.xdotool("mousedown", "1")
        for k in range(1, 11):  # a left drag of 80 px, in steps, as a hand moves
            window.xdotool("mousemove", str(cx + 8 * k), str(cy))
            time.sleep(0.03)
        window.xdotool("mouseup", "1")
        time.sleep(1.5)
        window.xdotool("click", "1")  # a click where it stands: the jab
        time.sleep(3.0)
        window.key("j")
        time.sleep(0.2)
        window.key("e")  # during the jab: queued, then played
        time.sleep(5.0)
        window.key("Escape")
        window.process.communicate(timeout=60)
    finally:
        if window.process.poll() is None:
            window.close()
    records = [json.loads(line) for line in log.read_text().splitlines()]
    upper = [r["player"]["upper"] for r in records]
    starts = [b for a, b in zip([None, *upper], upper, strict=False) if b is not None and a != b]
    hits = sum("jab_hit" in r["events"] for r in records)
    first_jab = next(k for k, u in enumerate(upper) if u == "jab")
    turned = np.linalg.norm(np.subtract(records[first_jab]["camera"]["eye"], records[0]["camera"]["eye"]))
    assert turned > 100  # the drag turned the camera (about 23°: 190 cm at the eye), and jabbed nothing
    assert hits == 2 and starts[-1] == "wave" and starts.count("jab") >= 1, (hits, starts)


def test_the_editor_selects_by_click_turns_by_gizmo_keys_with_k_and_undoes_with_ctrl_z(display, tmp_path):
    """The editor in a real window: the state the editor writes after every action says what each input did."""
    import types

    from engine.editing.picking import project
    from engine.skinning.sample import load_sample
    from game.editor_setup import editor_camera, view_area
    state_file = tmp_path / "state.json"
    size = (640, 470)  # within the server's 640x480 screen
    env = {**os.environ, "DISPLAY": display, "XDG_RUNTIME_DIR": os.environ.get("XDG_RUNTIME_DIR", "/tmp")}
    process = subprocess.Popen([sys.executable, "-m", "game", "edit", "--size", f"{size[0]}x{size[1]}", "--log",
                                str(state_file)], cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True)

    def xdotool(*args: str) -> str:
        run = subprocess.run(["xdotool", *args], env=env, capture_output=True, text=True, timeout=60)
        assert run.returncode == 0, run.stderr
        return run.stdout

    def state() -> dict:
        return json.loads(state_file.read_text())

    try:
        window = xdotool("search", "--sync", "--onlyvisible", "--name", "editor").split()[0]
        geometry = dict(line.split("=") for line in xdotool("getwindowgeometry", "--shell", window).split())
        left, top = int(geometry["X"]), int(geometry["Y"])
        time.sleep(2.0)
        character = load_sample()  # where the window's camera shows the forearm (the same framing, no GL)
        ax, ay, width, height = view_area(*size)
        camera = editor_camera(character, types.SimpleNamespace(camera_yaw=None, camera_pitch=None, size=size),
                               size=(width, height))
        forearm = character.skeleton.index("LeftForeArm")
        px, py, _ = project(camera.view_projection(), character.skeleton.bind_world[[forearm], :3, 3], (width, height))[0]
        x, y = int(left + ax + px), int(top + size[1] - (ay + py))
        xdotool("mousemove", str(x), str(y))
        time.sleep(0.3)
        xdotool("click", "1")
        time.sleep(0.6)
        assert state()["selected"] == ["LeftForeArm"] and state()["actions"][-1] == "select LeftForeArm (click)"
        before = state()["rotations"]["LeftForeArm"]
        xdotool("mousemove", str(x + 25), str(y))  # on the gizmo's rings, then a drag upwards
        time.sleep(0.3)
        xdotool("mousedown", "1")
        for k in range(1, 9):
            xdotool("mousemove", str(x + 25), str(y - 5 * k))
            time.sleep(0.05)
        xdotool("mouseup", "1")
        time.sleep(0.6)
        turned = state()
        assert turned["actions"][-1] == "rotate (gizmo)" and turned["rotations"]["LeftForeArm"] != before
        timeline = (slice(size[1] - 70, size[1]), slice(0, size[0]))  # the timeline panel, under the 3D view
        from PIL import ImageGrab

        def markers() -> int:
            grab = ImageGrab.grab(bbox=(left, top, left + size[0], top + size[1]), xdisplay=display).convert("RGB")
            image = np.asarray(grab).astype(int)[timeline]
            return int(((image[..., 0] > 220) & (image[..., 1] > 170) & (image[..., 2] < 60)).sum())
        assert markers() == 0
        xdotool("key", "k")
        time.sleep(0.6)
        assert state()["keys"] == {"LeftForeArm": [0]} and markers() > 20  # the key, yellow on the timeline
        xdotool("key", "ctrl+z")
        time.sleep(0.6)
        assert state()["keys"] == {} and state()["actions"][-1] == "undo" and markers() == 0
        hand = character.skeleton.index("RightHand")  # IK: the (unmoved) hand dragged by the gizmo centre, the arm follows
        px, py, _ = project(camera.view_projection(), character.skeleton.bind_world[[hand], :3, 3], (width, height))[0]
        x, y = int(left + ax + px), int(top + size[1] - (ay + py))
        xdotool("mousemove", str(int(left + ax + 8)), str(int(top + size[1] - ay - 8)))  # empty floor: select none,
        time.sleep(0.3)                                                             # so the gizmo is out of the way
        xdotool("click", "1")
        time.sleep(0.5)
        assert state()["selected"] == []
        xdotool("mousemove", str(x), str(y))
        time.sleep(0.3)
        xdotool("click", "1")
        time.sleep(0.5)
        xdotool("key", "i")
        time.sleep(0.4)
        xdotool("mousedown", "1")
        for k in range(1, 9):
            xdotool("mousemove", str(x - 3 * k), str(y + 4 * k))
            time.sleep(0.05)
        xdotool("mouseup", "1")
        time.sleep(0.6)
        # the hand stays selected first, and the joints the solve moved join it (so that K keys the arm's new pose)
        selected = state()["selected"]
        assert selected[0] == "RightHand" and {"RightArm", "RightForeArm"} <= set(selected), selected
        assert state()["actions"][-1] == "ik (gizmo)", state()["actions"][-3:]
        xdotool("key", "Escape")
        process.communicate(timeout=60)
        assert process.returncode == 0
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
