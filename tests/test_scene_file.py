"""Scenes as data: the demo's scene file plays as the scene built in code did, frame for frame; scene files
with glTF and FBX characters play; bad files are one line naming the file, the key and its line."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from engine.gameplay.input import parse_script
from engine.gameplay.playable import build_scene, frame_record
from game.scenes import SAMPLE_SCENE
from tests.conftest import ROOT, SHARED

SCRIPT = "hold W 1.5; tap J; hold W+Shift 1.0; tap E; hold A+W 1.2; wait 0.5"


def numbers(record) -> list[float]:
    if isinstance(record, dict):
        return [x for k in sorted(record) for x in numbers(record[k])]
    if isinstance(record, list):
        return [x for v in record for x in numbers(v)]
    return [float(record)] if isinstance(record, (int, float)) else []


def sample_log(frames: int = 300) -> list[dict]:
    """The demo's scene driven by SCRIPT at 60 Hz: one log record per frame."""
    game = build_scene(SAMPLE_SCENE, script=parse_script(SCRIPT))
    records = []
    for i in range(frames):
        if i:
            game.scene.advance(1 / 60)
        records.append(frame_record(game, first=not records))
    return records


def test_the_sample_scene_file_gives_the_log_it_was_recorded_with():
    """A regression check, not a reference: tests/data/sample_scene_log.jsonl is this engine's own log of the sample
    scene, recorded when its behaviour last changed on purpose (re-record with: python -m tests.test_scene_file). It
    catches an unintended change in any logged field; what is right is checked by the collision, game and stride
    tests against their own measures."""
    expected = [json.loads(line) for line in (ROOT / "tests" / "data" / "sample_scene_log.jsonl").read_text().splitlines()]
    for i, (got, record) in enumerate(zip(sample_log(len(expected)), expected, strict=True)):
        assert got["events"] == record["events"] and got["player"]["blend"].keys() == record["player"]["blend"].keys()
        assert got["player"]["upper"] == record["player"]["upper"]
        np.testing.assert_allclose(numbers(got), numbers(record), atol=2e-3, err_msg=f"frame {i}")


def scene(tmp_path, text: str) -> str:
    path = tmp_path / "scene.toml"
    path.write_text(text)
    return str(path)


def play(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "game", "--headless", *args], capture_output=True, text=True, cwd=ROOT,
                          timeout=300)


@pytest.mark.slow
def test_a_scene_of_a_gltf_player_and_fbx_and_lab_characters_plays_and_w_moves_the_player(tmp_path):
    from engine.cli import main
    assert main(["export", "sample", "--gltf", str(tmp_path / "guy.glb")]) == 0
    kenney = SHARED / "fbx" / "maya_kenney_character_7700_binary.fbx"
    fbx = (f'[[character]]\nrole = "clip"\nmodel = "{kenney}"\nclip = "Take_001"\nposition = [-200, 0, 100]\n'
           f'tint = [0.6, 0.8, 1.0]\n' if kenney.exists() else "")
    text = ('[camera]\ndistance = 600\n[[character]]\nrole = "player"\nmodel = "guy.glb"\n'
            'clips = { idle = "guy_idle", walk = "guy_walk", run = "guy_run" }\n'
            '[[character]]\nrole = "npc"\nmodel = "guy.glb"\nposition = [250, 0, 0]\ntint = [1.0, 0.5, 0.5]\n'
            'clips = { idle = "guy_idle", walk = "guy_walk" }\n'
            f'[[character]]\nrole = "idle"\nobj = "{ROOT / "assets/guy.obj"}"\nweights = "{ROOT / "assets/guy_weights.xml"}"\n'
            f'htr = ["{ROOT / "assets/guy_idle.htr"}"]\nclips = {{ idle = "guy_idle" }}\nposition = [0, 0, 300]\n'
            f'heading = 180\n{fbx}[[prop]]\ncenter = [0, 20, -300]\nsize = [100, 40, 100]\nkind = "ramp"\n')
    path = scene(tmp_path, text)
    run = play("--scene", path, "--frames", "90", "--input", "hold W 1.5", "--log", str(tmp_path / "log.jsonl"),
               "--screenshot", str(tmp_path / "shot.png"), "--size", "240x180")
    assert run.returncode == 0, run.stderr
    log = [json.loads(line) for line in (tmp_path / "log.jsonl").read_text().splitlines()]
    start, end = np.array(log[0]["player"]["position"]), np.array(log[-1]["player"]["position"])
    assert np.linalg.norm(end - start) > 50.0  # hold W walked the glTF player forwards
    from PIL import Image
    image = np.asarray(Image.open(tmp_path / "shot.png").convert("RGB")).astype(int)
    assert (np.abs(image - image[0, 0]).sum(axis=2) > 40).mean() > 0.05  # characters and ground drawn, not sky alone


@pytest.mark.parametrize("text, where, expected", [
    ('[[character]]\nrole = "player"\nmodle = "sample"\n', "line 3 [[character]] #1 modle", "unknown key 'modle'"),
    ('[[character]]\nrole = "player"\nposition = [0, 0]\n', "line 3 [[character]] #1 position",
     "expected 3 finite numbers, e.g. [0, 0, 0], got [0, 0]"),
    ('[[character]]\nrole = "player"\nscale = "big"\n', "line 3 [[character]] #1 scale", "expected int or float"),
    ('[[character]]\nrole = "player"\nmodel = "missing.glb"\n', "line 3 [[character]] #1 model",
     "no such file 'missing.glb' (paths are relative to the scene file)"),
    ('[[character]]\nrole = "player"\n[[character]]\nrole = "player"\n', "line 4 [[character]] #2 role",
     "a scene has one player; this is the second"),
    ('[[character]]\nrole = "hero"\n', "line 2 [[character]] #1 role", "expected one of player, npc, idle, clip"),
    ('[cameras]\ndistance = 3\n', "line 1 [cameras]", "unknown table [cameras]"),
    ('[[prop]]\ncenter = [0, 0, 0]\n[[character]]\nrole = "player"\n', "line 1 [[prop]] #1", "a prop needs size"),
    ('[[character]]\nrole = "player"\nclips = { idle = "sleep", walk = "walk" }\n', "line 3 [[character]] #1 clips",
     "the model has no clip 'sleep'"),
    ('[[character]]\nrole = "player"\nmodel = "guy.obj"\n', "line 3 [[character]] #1 model",
     'a character of the lab\'s three files takes obj = "guy.obj", weights = "guy_weights.xml", htr = ['),
])
def test_a_bad_scene_file_is_one_line_naming_the_file_the_key_and_its_line(tmp_path, text, where, expected):
    path = scene(tmp_path, text)
    run = play("--scene", path, "--frames", "1")
    assert run.returncode == 1
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {path}:{where}: ") and expected in lines[0], run.stderr


if __name__ == "__main__":
    (ROOT / "tests" / "data" / "sample_scene_log.jsonl").write_text("".join(json.dumps(r) + "\n" for r in sample_log()))
