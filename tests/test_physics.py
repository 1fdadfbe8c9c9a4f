"""Physics on MuJoCo: props that fall, stack, slide when pushed; scene files with dynamic props; bad input."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from engine.errors import EngineError, FormatError
from engine.physics import Collider, PhysicsSystem, RigidBody
from engine.scene import GameObject, Scene
from tests.conftest import ROOT


def world(*boxes, gravity=(0.0, -981.0, 0.0)):
    """A scene with the physics system and a 40 cm box (5 kg) at each centre."""
    scene = Scene()
    system = scene.add_system(PhysicsSystem(gravity))
    objects = []
    for k, centre in enumerate(boxes):
        box = GameObject(f"box{k}")
        box.position = centre
        box.add_component(Collider("box", size=(40.0, 40.0, 40.0)))
        box.add_component(RigidBody("dynamic", 5.0))
        objects.append(scene.add(box))
    return scene, system, objects


def run(scene, seconds: float) -> None:
    for _ in range(int(round(seconds * 60))):
        scene.update(1 / 60)


def test_a_box_dropped_from_two_metres_comes_to_rest_on_the_ground():
    scene, system, (box,) = world((0.0, 200.0, 0.0))
    heights = []
    for _ in range(180):
        scene.update(1 / 60)
        heights.append(box.position[1])
    falling = 200.0 - 0.5 * 981.0 * (np.arange(1, 21) / 60.0) ** 2  # the first third of a second: free fall
    assert np.abs(np.array(heights[:20]) - falling).max() < 1.0
    assert heights[-1] == pytest.approx(20.0, abs=0.2)  # and it rests on a face
    body = box.get_component(RigidBody)
    assert np.linalg.norm(body.velocity) < 0.1 and system.contacts_with(body) >= 4
    assert max(heights[-60:]) - min(heights[-60:]) < 0.05  # at rest for the last second


def test_a_stack_of_three_stands_until_it_is_pushed():
    scene, system, stack = world(*[(0.0, 20.0 + 40.0 * k + 0.01, 0.0) for k in range(3)])
    start = np.array([b.position for b in stack])
    run(scene, 5.0)
    assert np.abs(np.array([b.position for b in stack]) - start).max() < 0.5  # it stands, 5 s
    stack[1].get_component(RigidBody).set_motion((300.0, 0.0, 0.0))  # a shove to the middle box
    run(scene, 2.0)
    moved = np.array([b.position for b in stack]) - start
    assert moved[1, 0] > 20.0 and stack[1].position[1] < start[1, 1] - 10  # out from under the top one, fallen
    assert all(b.position[1] > 15.0 for b in stack)  # (nothing through the ground)


def test_the_batch_and_the_reference_step_alike_and_a_nan_state_is_put_back(recwarn):
    a, _, (box_a,) = world((0.0, 100.0, 0.0))
    b, _, (box_b,) = world((0.0, 100.0, 0.0))
    b.batched = False
    run(a, 1.0)
    run(b, 1.0)
    assert np.array_equal(box_a.position, box_b.position)
    scene, system, (box,) = world((0.0, 100.0, 0.0))
    run(scene, 0.5)
    before = box.position.copy()
    system.data.qvel[:] = np.nan  # what an unstable simulation leaves
    scene.update(1 / 60)
    assert np.isfinite(box.position).all() and np.abs(box.position - before).max() < 1.0
    assert any("unstable" in str(w.message) for w in recwarn.list)


def test_bodies_refuse_what_cannot_be_simulated_in_one_line():
    with pytest.raises(EngineError, match="positive mass"):
        RigidBody("dynamic", 0.0)
    with pytest.raises(EngineError, match="size of three positive numbers"):
        Collider("box", size=(10.0, 0.0, 10.0))
    with pytest.raises(EngineError, match="height above twice its radius"):
        Collider("capsule", radius=20.0, height=30.0)
    with pytest.raises(EngineError, match="gravity must be three finite numbers"):
        PhysicsSystem((0.0, float("nan"), 0.0))
    scene = Scene()
    scene.add_system(PhysicsSystem())
    loose = GameObject("loose")
    loose.add_component(RigidBody("dynamic", 1.0))
    with pytest.raises(EngineError, match="loose: a RigidBody needs a Collider"):
        scene.add(loose)
        scene.update(1 / 60)


SCENE = """
[[character]]
role = "player"
model = "sample"
position = [0, 0, 0]

[[prop]]
kind = "dynamic"
center = [0, 20, 120]
size = [40, 40, 40]
mass = 5

[[prop]]
kind = "dynamic"
center = [200, 300, 0]
size = [40, 40, 40]
mass = 5

[[prop]]
center = [-300, 40, 0]
size = [80, 80, 80]
"""


def play(tmp_path, name: str, text: str, frames: int, script: str) -> list[dict]:
    scene = tmp_path / f"{name}.toml"
    scene.write_text(text)
    log = tmp_path / f"{name}.jsonl"
    done = subprocess.run([sys.executable, "-m", "game", "--headless", "--scene", str(scene), "--frames", str(frames),
                           "--input", script, "--log", str(log)], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert done.returncode == 0, done.stderr
    return [json.loads(line) for line in log.read_text().splitlines()]


def test_a_scene_file_with_dynamic_props_logs_them_the_player_pushes_one_and_the_log_is_the_same_twice(tmp_path):
    log = play(tmp_path, "boxes", SCENE, 120, "hold W 1.5")
    first, last = log[0], log[-1]
    assert [p["kind"] for p in first["props"]] == ["dynamic", "dynamic", "box"]
    assert first["props"][2]["min"] == [-340.0, 0.0, -40.0] and "min" not in last["props"][2]  # (boxes: once)
    pushed, dropped = last["props"][0], last["props"][1]
    assert pushed["position"][2] > 140.0 and pushed["position"][1] == pytest.approx(20.0, abs=0.5)  # slid ahead of it
    assert dropped["position"][1] == pytest.approx(20.0, abs=0.5) and len(dropped["rotation"]) == 4
    gap = pushed["position"][2] - last["player"]["position"][2]
    assert gap >= 20.0 + last["player"]["radius"] - 1.0  # the box ahead of the capsule, not inside it
    assert last["player"]["name"] == "player" and last["player"]["physics"] == "animated"
    assert in_process(tmp_path, SCENE, 120, "hold W 1.5") == in_process(tmp_path, SCENE, 120, "hold W 1.5")


def in_process(tmp_path, text: str, frames: int, script: str) -> list[dict]:
    """The same scene's log, built and stepped in this process (as the game's headless run steps it)."""
    from engine.gameplay.input import parse_script
    from engine.gameplay.playable import build_scene, frame_record
    scene = tmp_path / "again.toml"
    scene.write_text(text)
    game = build_scene(scene, script=parse_script(script))
    lines = []
    for _ in range(frames):
        game.scene.advance(1 / 60)
        lines.append(frame_record(game, first=not lines))
    return lines


BAD = [  # (the scene with one thing wrong, what the line says)
    (SCENE.replace("size = [40, 40, 40]\nmass = 5", "size = [40, 40, 40]\nmass = -5", 1),
     "line 11 [[prop]] #1 mass: expected a mass above 0 (kg), got -5"),
    (SCENE.replace("size = [80, 80, 80]", "size = [80, 80, 80]\nmass = 3", 1),
     'line 22 [[prop]] #3 mass: only a kind = "dynamic" prop has a mass'),
    (SCENE.replace("size = [40, 40, 40]\nmass = 5", "size = [40, 0, 40]\nmass = 5", 1),
     "line 10 [[prop]] #1 size: every size must be above 0"),
    ("[physics]\ngravity = [0, nan, 0]\n" + SCENE, "line 2 [physics] gravity: expected 3 finite numbers"),
    ("[physics]\nstep = 0\n" + SCENE, "line 2 [physics] step: expected a physics step above 0"),
]


@pytest.mark.parametrize("text, expected", BAD, ids=["mass", "static mass", "size", "gravity", "step"])
def test_bad_physics_in_a_scene_file_is_one_line_naming_the_key_and_its_line(tmp_path, text, expected):
    import re

    from engine.gameplay.scene_file import read_scene
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(FormatError, match=re.escape(f"{path}:{expected}")):
        read_scene(path)
