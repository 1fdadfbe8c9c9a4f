"""The windowed viewer and game under Xvfb, driven by real key events from xdotool, checked on screen pixels.

Skipped when Xvfb or xdotool is missing (``.ci/run`` installs both). With no window manager, keys go to the
window under the pointer, so the pointer is parked on the window first.

Each step waits for what the app shows or writes (its pixels, its ``--log``), polling up to a deadline, never a fixed
sleep: a loaded machine only makes the wait longer. The few pauses left are input's own pace (a key held for a time,
a drag in steps, a pointer that rests where it will click so the editor has drawn a frame with it there).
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
REST = 0.4  # s: a pointer at rest before it clicks, as a hand's (input pace, not a wait for the app)


def until(check, timeout: float = 60.0):
    """``check()`` polled every 0.1 s until it gives neither None nor False, or ``timeout`` s pass: its last value (the
    caller asserts it)."""
    deadline = time.monotonic() + timeout
    while True:
        value = check()
        if (value is not None and value is not False) or time.monotonic() > deadline:
            return value
        time.sleep(0.1)


def drawn(image: np.ndarray) -> bool:
    """The window shows a frame: not one colour, not black."""
    return bool(image.std() > 10 and (image.sum(axis=2) < 30).mean() < 0.5)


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
        assert until(lambda: drawn(self.pixels()), 120), "the window drew no frame"  # (its shaders compile first)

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

    def shows(self, check, timeout: float = 60.0) -> np.ndarray:
        """The window's pixels once ``check(pixels)`` holds (asserted, within ``timeout`` s)."""
        def matching() -> np.ndarray | None:
            image = self.pixels()
            return image if check(image) else None
        image = until(matching, timeout)
        assert image is not None, f"the window did not show it within {timeout} s"
        return image

    def still(self, region=(slice(None), slice(None))) -> np.ndarray:
        """The pixels once two grabs 0.3 s apart agree in ``region`` (a paused picture)."""
        def settled():
            first = self.pixels()
            time.sleep(0.3)
            second = self.pixels()
            return second if (np.abs(second[region] - first[region]).sum(axis=2) > 30).sum() == 0 else None
        image = until(settled, 60)
        assert image is not None, "the picture did not settle"
        return image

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
        closer = window.shows(lambda im: silhouette(im) > 1.15 * silhouette(start))
        white = lambda im: int((im > 240).all(axis=2).sum())  # noqa: E731
        window.key("b")  # B alone: the joints drawn over the mesh
        window.shows(lambda im: white(im) > white(closer) + 50)
        window.key("Tab")  # the selected joint: a large yellow point
        window.shows(lambda im: ((im[..., 0] > 220) & (im[..., 1] > 170) & (im[..., 2] < 80)).sum() > 40)
    finally:
        window.close()


def test_the_game_walks_the_player_on_w(display):
    window = Window(display, "--npcs", "2", "--no-texture")
    try:
        start = window.pixels()
        window.key("w", hold=1.5)  # the player walks away from the camera, which follows: the ground scrolls
        window.shows(lambda im: (np.abs(im - start).sum(axis=2) > 40).mean() > 0.01)
    finally:
        window.close()


def test_k_switches_the_viewer_to_dual_quaternions(display):
    window = Window(display, "view", "--no-texture", "--clip", "jab")
    try:
        body = (slice(0, SIZE[1] - 40), slice(0, SIZE[0]))  # above the HUD, whose fps figure moves on its own
        window.key("space")  # paused in the jab: only K changes the picture now
        linear = window.still(body)
        changes = lambda im: int((np.abs(im[body] - linear[body]).sum(axis=2) > 30).sum())  # noqa: E731
        window.key("k")  # on a first run K waits for its kernels, compiled in the background
        dq = window.shows(lambda im: changes(im) > 20, timeout=120)
        assert changes(dq) < 0.1 * silhouette(linear) * SIZE[0] * SIZE[1], changes(dq)  # near the joints, not all over
        window.key("k")
        window.shows(lambda im: changes(im) < 5)  # and back to the linear blend
    finally:
        window.close()


def test_in_the_game_a_drag_orbits_without_jabbing_a_click_jabs_and_j_then_e_plays_both(display, tmp_path):
    """Real pointer and key events: the log the window writes as it plays (a line a frame) says what played."""
    log = tmp_path / "window.jsonl"
    window = Window(display, "--npcs", "0", "--no-texture", "--log", str(log))

    def records() -> list[dict]:
        lines = log.read_text().splitlines() if log.exists() else []
        return [json.loads(line) for line in lines if line.endswith("}")]  # (a line being written is left)

    def playing() -> str | None:  # the upper layer's clip now
        return (records() or [{"player": {"upper": None}}])[-1]["player"]["upper"]
    try:
        cx, cy = window.x + SIZE[0] // 2, window.y + SIZE[1] // 2
        window.xdotool("mousemove", str(cx), str(cy))
        window.xdotool("mousedown", "1")
        for k in range(1, 11):  # a left drag of 80 px, in steps, as a hand moves
            window.xdotool("mousemove", str(cx + 8 * k), str(cy))
            time.sleep(0.03)
        window.xdotool("mouseup", "1")
        start = records()[0]["camera"]["eye"]
        assert until(lambda: np.linalg.norm(np.subtract(records()[-1]["camera"]["eye"], start)) > 100)  # turned
        time.sleep(REST)
        window.xdotool("click", "1")  # a click where it stands: the jab
        assert until(lambda: playing() == "jab")
        assert until(lambda: playing() != "jab")  # it plays out
        window.key("j")
        assert until(lambda: playing() == "jab")
        window.key("e")  # during the jab: queued, then played
        assert until(lambda: playing() == "wave")
        window.key("Escape")
        window.process.communicate(timeout=60)
    finally:
        if window.process.poll() is None:
            window.close()
    records = records()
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

    def state() -> dict:  # written (atomically) after every action; {} before the first
        return json.loads(state_file.read_text()) if state_file.exists() else {}

    from PIL import ImageGrab

    def screen() -> np.ndarray:
        grab = ImageGrab.grab(bbox=(left, top, left + size[0], top + size[1]), xdisplay=display).convert("RGB")
        return np.asarray(grab).astype(int)

    try:
        window = xdotool("search", "--sync", "--onlyvisible", "--name", "editor").split()[0]
        geometry = dict(line.split("=") for line in xdotool("getwindowgeometry", "--shell", window).split())
        left, top = int(geometry["X"]), int(geometry["Y"])
        assert until(lambda: drawn(screen()), 120), "the editor drew no frame"
        character = load_sample()  # where the window's camera shows the forearm (the same framing, no GL)
        ax, ay, width, height = view_area(*size)
        camera = editor_camera(character, types.SimpleNamespace(camera_yaw=None, camera_pitch=None, size=size),
                               size=(width, height))
        forearm = character.skeleton.index("LeftForeArm")
        px, py, _ = project(camera.view_projection(), character.skeleton.bind_world[[forearm], :3, 3], (width, height))[0]
        x, y = int(left + ax + px), int(top + size[1] - (ay + py))
        xdotool("mousemove", str(x), str(y))
        time.sleep(REST)
        xdotool("click", "1")
        assert until(lambda: state().get("actions", [None])[-1] == "select LeftForeArm (click)")
        assert state()["selected"] == ["LeftForeArm"]
        before = state()["rotations"]["LeftForeArm"]
        xdotool("mousemove", str(x + 25), str(y))  # on the gizmo's rings, then a drag upwards
        time.sleep(REST)
        xdotool("mousedown", "1")
        for k in range(1, 9):
            xdotool("mousemove", str(x + 25), str(y - 5 * k))
            time.sleep(0.05)
        xdotool("mouseup", "1")
        assert until(lambda: state()["actions"][-1] == "rotate (gizmo)")
        assert state()["rotations"]["LeftForeArm"] != before
        timeline = (slice(size[1] - 70, size[1]), slice(0, size[0]))  # the timeline panel, under the 3D view

        def markers() -> int:
            image = screen()[timeline]
            return int(((image[..., 0] > 220) & (image[..., 1] > 170) & (image[..., 2] < 60)).sum())
        assert markers() == 0
        xdotool("key", "k")
        assert until(lambda: state()["keys"] == {"LeftForeArm": [0]})
        assert until(lambda: markers() > 20)  # the key, yellow on the timeline
        xdotool("key", "ctrl+z")
        assert until(lambda: state()["actions"][-1] == "undo")
        assert state()["keys"] == {} and until(lambda: markers() == 0)
        hand = character.skeleton.index("RightHand")  # IK: the (unmoved) hand dragged by the gizmo centre, the arm follows
        px, py, _ = project(camera.view_projection(), character.skeleton.bind_world[[hand], :3, 3], (width, height))[0]
        x, y = int(left + ax + px), int(top + size[1] - (ay + py))
        xdotool("mousemove", str(int(left + ax + 8)), str(int(top + size[1] - ay - 8)))  # empty floor: select none,
        time.sleep(REST)                                                            # so the gizmo is out of the way
        xdotool("click", "1")
        assert until(lambda: state()["actions"][-1] == "select none (click)") and state()["selected"] == []
        xdotool("mousemove", str(x), str(y))
        time.sleep(REST)
        xdotool("click", "1")
        assert until(lambda: state()["actions"][-1] == "select RightHand (click)")
        xdotool("key", "i")
        assert until(lambda: state()["actions"][-1] == "gizmo ik")
        time.sleep(REST)
        xdotool("mousedown", "1")
        for k in range(1, 9):
            xdotool("mousemove", str(x - 3 * k), str(y + 4 * k))
            time.sleep(0.05)
        xdotool("mouseup", "1")
        assert until(lambda: state()["actions"][-1] == "ik (gizmo)"), state()["actions"][-3:]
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
