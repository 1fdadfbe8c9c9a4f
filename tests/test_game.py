"""The playable scene, driven by scripted input: movement, blend space, foot skate, layers, events, rendering."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from engine.animation.animator import Animator
from engine.animation.layers import joint_mask
from engine.errors import EngineError
from engine.gameplay.input import InputState, ScriptedInput, parse_script
from engine.gameplay.playable import build_scene, frame_record
from engine.gameplay.wander import WanderingController
from engine.maths import quat_multiply
from engine.rendering.camera import ground_axes
from engine.scene.scene import Scene
from game.scenes import SAMPLE_SCENE
from tests.conftest import ROOT, picture_from_above

STEP = 1 / 60


def build(npcs: int = 8, script=None, path: str = "palette"):
    """The demo's scene (game/scenes/sample.toml) with ``npcs`` NPCs."""
    return build_scene(SAMPLE_SCENE, npcs=npcs, script=script, path=path)


def play(script: str, seconds: float, npcs: int = 0):
    """Run the scene ``seconds`` at 60 Hz under ``script``; the game and one log record per step."""
    game = build(npcs=npcs, script=parse_script(script))
    records = []
    for _ in range(int(round(seconds / STEP))):
        game.scene.advance(STEP)
        records.append(frame_record(game))
    return game, records


def test_holding_w_walks_forward_along_the_camera_then_releasing_returns_to_idle():
    game, records = play("hold W 2.0; wait 1.5", 3.5)
    forward, _ = ground_axes(game.camera.yaw)
    at_release = next(r for r in records if r["t"] >= 2.0 - 1e-9)
    moved = np.array(at_release["player"]["position"]) @ forward
    assert moved >= 0.75 * game.walk_speed * 2.0, (moved, game.walk_speed)
    assert at_release["player"]["blend"]["walk"] > 0.9
    assert records[-1]["player"]["blend"]["idle"] == 1.0 and records[-1]["player"]["speed"] == 0.0


def test_shift_runs_and_the_speeds_come_from_the_clips_strides():
    game, records = play("hold W+Shift 2.0", 2.0)
    assert 60 < game.walk_speed < game.run_speed  # measured from the clips' planted feet, cm/s
    assert records[-1]["player"]["speed"] == pytest.approx(game.run_speed, abs=1e-3)
    assert records[-1]["player"]["blend"]["run"] == pytest.approx(1.0)


def contact_drifts(records, after: float) -> list[float]:
    """Per contact phase of the lower foot (within 2 cm of the lowest foot height): its largest horizontal
    drift from where it touched down, in cm."""
    t = np.array([r["t"] for r in records])
    feet = np.array([[r["player"]["feet"]["left"], r["player"]["feet"]["right"]] for r in records])
    ground = feet[:, :, 1].min()
    lower = np.argmin(feet[:, :, 1], axis=1)
    contact = (feet[np.arange(len(t)), lower, 1] <= ground + 2.0) & (t > after)
    drifts, k = [], 0
    while k < len(t):
        if not contact[k]:
            k += 1
            continue
        foot, start = lower[k], k
        while k < len(t) and contact[k] and lower[k] == foot:
            k += 1
        path = feet[start:k, foot][:, [0, 2]]
        drifts.append(float(np.linalg.norm(path - path[0], axis=1).max()))
    return drifts[1:-1]  # whole phases only


@pytest.mark.parametrize("keys", ["W", "W+Shift"])
def test_foot_skate_at_steady_walk_and_run_is_under_2_cm_per_contact_phase(keys):
    _, records = play(f"hold {keys} 5.0", 5.0)
    drifts = contact_drifts(records, after=1.5)  # steady: well past the acceleration
    assert len(drifts) >= 4
    assert max(drifts) < 2.0, drifts


def joint_angles(game) -> np.ndarray:
    """Each joint's local rotation as an angle from the bind pose's, degrees."""
    return game.player.pose.rotations.copy()


def angle_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    d = quat_multiply(a * np.array([-1, -1, -1, 1]), b)
    return np.degrees(2 * np.arccos(np.clip(np.abs(d[..., 3]), 0, 1)))


def test_a_jab_while_walking_moves_the_arms_only_and_the_spine_blends_without_a_jump():
    plain = build(npcs=0, script=parse_script("hold W 3.0"))
    jab = build(npcs=0, script=parse_script("hold W 1.0; tap J; hold W 2.0"))
    skeleton = plain.player.skeleton
    mask = joint_mask(skeleton, "Spine1", ramp=1)
    legs = [skeleton.index(n) for n in skeleton.names if "Leg" in n or "Foot" in n or "Toe" in n]
    arm, spine = skeleton.index("RightForeArm"), skeleton.index("Spine")
    assert mask[legs].max() == 0 and mask[arm] == 1 and 0 < mask[spine] < 1
    leg_diff, arm_diff, spine_steps, plain_steps = 0.0, 0.0, [], []
    last_jab, last_plain = None, None
    for _ in range(180):
        plain.scene.advance(STEP)
        jab.scene.advance(STEP)
        a, b = joint_angles(plain), joint_angles(jab)
        leg_diff = max(leg_diff, float(angle_between(a[legs], b[legs]).max()))
        arm_diff = max(arm_diff, float(angle_between(a[arm], b[arm])))
        if last_jab is not None:
            spine_steps.append(float(angle_between(last_jab[[spine, spine + 1]], b[[spine, spine + 1]]).max()))
            plain_steps.append(float(angle_between(last_plain[[spine, spine + 1]], a[[spine, spine + 1]]).max()))
        last_jab, last_plain = b, a
    assert leg_diff < 1.0  # the legs follow the walk cycle
    assert arm_diff > 20.0  # the arm jabs
    assert max(spine_steps) < max(plain_steps) + 3.0  # no jump at the mask boundary as the layer fades in/out
    animator = jab.player.get_component(Animator)
    hits = [t for t, name in animator.fired if name == "jab_hit"]
    assert len(hits) == 1 and hits[0] == pytest.approx(1.0 + 0.4 * 1.5, abs=2 * STEP)


def test_the_scene_steps_at_a_fixed_rate_and_drops_a_long_stall():
    scene = Scene(step=1 / 60, max_steps=5)
    assert scene.advance(0.05) == 3 and scene.time == pytest.approx(0.05)
    assert scene.advance(1.0) == 5  # a one-second stall: five steps, the rest dropped
    assert scene.advance(0.0) <= 1


def test_scripts_hold_tap_and_wait():
    state = InputState()
    script = ScriptedInput(state, parse_script("hold W+Shift 0.05; tap J\nwait 0.02 # a pause"))
    held = []
    for _ in range(8):
        script.update(STEP)
        held.append(sorted(state.held))
    assert held[:3] == [["forward", "run"]] * 3 and held[3:] == [[]] * 5
    assert state.consume("jab") and not state.consume("jab")
    for bad in ("hold W", "jump 2", "tap Q", "wait -1"):
        with pytest.raises(EngineError, match="--input: command 1"):
            parse_script(bad)


def test_the_controller_limits_acceleration_and_turns_the_body_to_its_motion():
    game, records = play("hold D 1.5", 1.5)
    speeds = [r["player"]["speed"] for r in records]
    assert speeds[0] <= 500.0 * STEP + 1e-6  # limited acceleration
    controller_heading = game.player.rotation
    facing = np.array([2 * (controller_heading[0] * controller_heading[2] + controller_heading[3] * controller_heading[1]),
                       0.0, 1 - 2 * (controller_heading[0] ** 2 + controller_heading[1] ** 2)])
    _, right = ground_axes(game.camera.yaw)
    assert facing @ right > 0.99  # facing where it walks: to the camera's right


def test_npcs_share_the_players_bind_data_and_wander():
    game, records = play("wait 6", 6.0, npcs=4)
    assert all(n.data is game.player.data for n in game.npcs)
    assert all(n.vertices is not game.player.vertices for n in game.npcs)
    moved = [np.linalg.norm(n.position - n.get_component(WanderingController).home) for n in game.npcs]
    assert sum(m > 20.0 for m in moved) >= 2, moved


def run_game(tmp_path, *args):
    run = subprocess.run([sys.executable, "-m", "game", "--headless", "--size", "640x480", *args],
                         capture_output=True, text=True, cwd=ROOT, timeout=300)
    if run.returncode != 0 and "cannot create a headless OpenGL context" in run.stderr:
        pytest.skip(run.stderr.strip())
    assert run.returncode == 0, run.stderr
    return run


@pytest.mark.render
def test_the_scene_renders_the_player_and_npcs_moving_into_a_screenshot_gif_and_log(tmp_path):
    shot, gif, log = tmp_path / "scene.png", tmp_path / "scene.gif", tmp_path / "scene.jsonl"
    run_game(tmp_path, "--frames", "24", "--fps", "12", "--input", "hold W 1.0; tap J; hold W+Shift 1.0",
             "--screenshot", str(shot), "--record", str(gif), "--log", str(log))
    image = np.asarray(Image.open(shot).convert("RGB")).astype(int)
    assert image.shape == (480, 640, 3)
    frames = []
    with Image.open(gif) as animation:
        for k in range(animation.n_frames):
            animation.seek(k)
            frames.append(np.asarray(animation.convert("RGB")).astype(int))
    assert len(frames) == 24
    # the player stands mid-image, in front of the camera: a silhouette unlike the ground around it
    ground = np.median(image[-20:].reshape(-1, 3), axis=0)
    centre = image[120:340, 260:380]
    assert (np.abs(centre - ground).sum(axis=2) > 80).mean() > 0.1
    # NPCs and props elsewhere, and the picture changes as everyone moves
    assert (np.abs(frames[0] - frames[-1]).sum(axis=2) > 60).mean() > 0.01
    lines = [json.loads(line) for line in log.read_text().splitlines()]
    assert len(lines) == 24 and set(lines[0]["player"]) >= {"position", "speed", "blend", "feet"}
    assert lines[-1]["player"]["blend"]["run"] > 0.5


@pytest.mark.render
def test_every_npc_in_view_is_drawn_where_it_stands():
    from engine.rendering.context import headless_context
    window = headless_context()
    try:
        game = build(npcs=8, script=parse_script("wait 2"))
        view, image = picture_from_above(game, pitch=60.0, length=1500.0, steps=60, size=(640, 480), step=STEP)
        ground = np.median(image.reshape(-1, 3), axis=0)
        seen = 0
        for character in [game.player, *game.npcs]:
            x, y = view.pixel_of(character.world_position + [0, 120, 0], (640, 480))  # the chest
            if 10 <= x < 630 and 10 <= y < 470:
                patch = image[int(y) - 4:int(y) + 5, int(x) - 4:int(x) + 5]
                assert np.abs(patch - ground).sum(axis=2).max() > 90, character.name  # not the ground: drawn
                seen += 1
        assert seen >= 6
    finally:
        window.close()


def test_the_animator_crossfades_between_named_clips():
    from engine.skinning.sample import load_sample
    guy = load_sample()
    animator = guy.animator  # load() gave it one: the one player of its clips
    animator.set_clips({c.name.split("_", 1)[-1]: c for c in guy.clips})
    assert [type(c) for c in guy.components].count(Animator) == 1
    animator.play("idle", fade=0)
    guy.update(STEP)
    idle = guy.pose.rotations.copy()
    animator.play("wave", fade=0.5)
    guy.update(STEP)
    early = guy.pose.rotations.copy()
    for _ in range(40):
        guy.update(STEP)
    wave = guy.clips[4]
    arm = guy.skeleton.index("RightArm")
    assert angle_between(early[arm], idle[arm]) < 2.0  # a fade starts where the old clip was
    expected = wave.rotations[int(round(41 * STEP * wave.fps)) % wave.num_frames, arm]
    assert angle_between(guy.pose.rotations[arm], expected) < 3.0  # and ends on the new clip


def test_the_blend_space_weighs_its_neighbours_and_shares_one_phase():
    from engine.animation.blend_space import BlendPoint, BlendSpace1D
    from engine.skinning.sample import load_sample
    clips = {c.name.split("_", 1)[-1]: c for c in load_sample().clips}
    space = BlendSpace1D([BlendPoint("idle", clips["idle"], 0.0), BlendPoint("walk", clips["walk"], 75.0),
                          BlendPoint("run", clips["run"], 190.0)])
    assert space.weights(0) == {"idle": 1.0, "walk": 0.0, "run": 0.0}
    assert space.weights(132.5) == pytest.approx({"idle": 0.0, "walk": 0.5, "run": 0.5})
    assert space.weights(500)["run"] == 1.0
    walk_cycle, run_cycle = 32 / 30, 20 / 30
    assert space.cycle_duration(132.5) == pytest.approx((walk_cycle + run_cycle) / 2)
    assert space.cycle_duration(10.0) == pytest.approx(walk_cycle)  # from standing: the walk's rate
    space.advance(0.25 * walk_cycle, 75.0)
    assert space.phase == pytest.approx(0.25)  # walk and run are both a quarter through their cycles


def test_the_follow_camera_eases_towards_the_player():
    game, _ = play("hold W 2.0", 2.0)
    aim = game.player.world_position + [0, game.follow.height, 0]
    assert np.linalg.norm(game.camera.target - aim) < 0.25 * game.walk_speed  # lags by about the smoothing time
    game.follow.zoom(2)
    game.follow.orbit(30, 0)
    game.scene.advance(STEP)
    assert game.follow.length < 520 and game.camera.distance < 520 and game.camera.yaw == pytest.approx(210.0)


def test_a_script_file_drives_the_player_and_a_missing_one_is_one_line(tmp_path):
    from engine.gameplay.input import read_script
    (tmp_path / "walk.txt").write_text("# walk, then jab\nhold W 1.0\ntap J\n")
    commands = read_script(tmp_path / "walk.txt")
    assert [c.verb for c in commands] == ["hold", "tap"]
    with pytest.raises(EngineError, match="nope.txt: cannot read the script"):
        read_script(tmp_path / "nope.txt")
    game = build(npcs=0, script=commands)
    for _ in range(70):
        game.scene.advance(STEP)
    assert np.linalg.norm(game.player.position) > 0.5 * game.walk_speed * 1.0
    assert game.player.get_component(Animator).layer("upper").playing  # the tap started the jab


if __name__ == "__main__":  # the foot skate docs/game-makers.md quotes: python -m tests.test_game
    for keys, gait in (("W", "walk"), ("W+Shift", "run")):
        _, records = play(f"hold {keys} 5.0", 5.0)
        drifts = contact_drifts(records, after=1.5)
        print(f"steady {gait} on flat ground: the lower foot's largest drift over a contact phase {max(drifts):.2f} cm "
              f"({len(drifts)} phases)")
