"""Bring your own character: a scene of ``model =`` lines alone (no clips, feet or speeds) plays, each character
with the clips its names give, legs found from its rig, its own measured walk, and its texture."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from engine.animation.clip_roles import find_roles, words
from engine.animation.legs import find_legs
from engine.animation.stride import stride_speed
from tests.conftest import ROOT, SHARED
from tests.quadruped import quadruped

GREENMAN = SHARED / "gltf" / "greenman.glb"
KENNEY = SHARED / "fbx" / "maya_kenney_character_7700_binary.fbx"


class Clip:
    def __init__(self, name: str, frames: int = 30):
        self.name, self.num_frames, self.duration, self.fps = name, frames, frames / 30, 30.0


def test_clips_are_found_by_the_names_they_have_in_the_wild():
    cases = [(["Idle", "Walking", "Running", "Punch", "Wave"], {"idle": "Idle", "walk": "Walking", "run": "Running",
                                                                 "jab": "Punch", "wave": "Wave"}),
             (["TPose", "idle_loop", "Walk_A", "Walk_Back", "Run_Fast"], {"idle": "idle_loop", "walk": "Walk_A",
                                                                          "run": "Run_Fast"}),
             (["Armature|walk_cycle", "Armature|IdleBreathing", "Armature|RunLeft", "Armature|Run"],
              {"walk": "Armature|walk_cycle", "idle": "Armature|IdleBreathing", "run": "Armature|Run"})]
    for names, expected in cases:
        found = find_roles([Clip(n) for n in names])
        assert {role: clip.name for role, clip in found.items()} == expected, names
    assert "idle" not in find_roles([Clip("Idle", frames=1), Clip("Walk"), Clip("Run")])  # one frame: never idle
    assert words("WalkCycle_02") == ["walk", "cycle", "02"]


def test_one_clip_walks_and_its_first_frame_held_is_the_idle():
    from engine.skinning.sample import load_sample
    walk = next(c for c in load_sample().clips if c.name.endswith("walk"))
    walk.name = "Take 001"
    found = find_roles([walk])
    assert found["walk"] is walk and found["idle"].num_frames > 1
    assert np.array_equal(found["idle"].rotations[-1], walk.rotations[0])


def test_legs_are_found_from_the_bind_pose_whatever_the_names_and_parents():
    """The sample's rig with every joint renamed and its feet hung under the root, as IK rigs do."""
    from engine.animation.clip import Skeleton
    from engine.skinning.sample import load_sample
    rig = load_sample().skeleton
    names = [f"bone_{k}" for k in range(len(rig))]
    parents = np.array(rig.parents)
    local = rig.bind_local.copy()
    for foot in ("LeftFoot", "RightFoot"):
        j = rig.index(foot)
        parents[j], local[j] = 0, np.linalg.inv(rig.bind_world[0]) @ rig.bind_world[j]
    legs = find_legs(Skeleton(names, parents, local))
    assert [names[j] for j in legs.feet] == [f"bone_{rig.index('LeftFoot')}", f"bone_{rig.index('RightFoot')}"]
    assert not legs.chains  # the foot hangs under the root: no two-bone chain, but it still gives the stride


def scene_of_models(folder, models: dict[str, str]) -> str:
    lines = []
    for k, (role, model) in enumerate(models.items()):
        role = role.split(":")[0]
        lines += ["[[character]]", f'role = "{role}"', f'model = "{model}"', f"position = [{300 * k}, 0, 0]", ""]
    path = folder / "own.toml"
    path.write_text("\n".join(lines))
    return path


@pytest.fixture
def models(tmp_path):
    if not GREENMAN.exists() or not KENNEY.exists():
        pytest.skip("the shared glTF and FBX characters are not here (set SKINNING_SHARED)")
    obj = quadruped(tmp_path)
    run = subprocess.run([sys.executable, "-m", "engine", "export", str(obj), "--gltf", str(tmp_path / "quad.glb")],
                         capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert run.returncode == 0, run.stderr
    return {"player": str(GREENMAN), "npc:kenney": str(KENNEY), "npc:quad": "quad.glb", "npc:sample": "sample"}


def test_a_scene_of_model_lines_alone_plays_every_npc_at_its_own_measured_speed(tmp_path, models):
    from engine.gameplay.input import parse_script
    from engine.gameplay.playable import build_scene, legs_of
    from engine.gameplay.wander import WanderingController
    game = build_scene(scene_of_models(tmp_path, models), script=parse_script("hold W 2"))
    assert any(note.startswith(f"{GREENMAN}: idle = 1_idle, walk = 2_move") for note in game.notes), game.notes
    assert len(game.npcs) == 3
    for npc in game.npcs:
        legs = legs_of(npc.data)
        feet = tuple(npc.data.skeleton.names[j] for j in legs.feet[:2])
        walk = npc.animator.clips["walk"]
        controller = next(c for c in npc.components if isinstance(c, WanderingController))
        assert controller.walk_speed == pytest.approx(stride_speed(walk, npc.data.skeleton, feet).speed)
        assert controller.walk_speed > 5.0, npc.name
    quad = game.npcs[1]
    assert len(legs_of(quad.data).feet) == 4
    start = game.player.world_position.copy()
    for _ in range(120):
        game.scene.advance(1 / 60)
    assert np.linalg.norm(game.player.world_position - start) > 0.5 * game.walk_speed


def test_a_textured_model_in_a_scene_is_drawn_textured_and_no_line_names_a_temporary_file(tmp_path, models):
    from PIL import Image
    path = scene_of_models(tmp_path, {"player": models["player"]})
    shots = {}
    for name, extra in (("textured", []), ("untextured", ["--no-texture"])):
        shot = tmp_path / f"{name}.png"
        run = subprocess.run([sys.executable, "-m", "game", "--scene", str(path), "--headless", "--size", "160x120",
                              "--frames", "3", "--screenshot", str(shot), *extra], capture_output=True, text=True,
                             cwd=ROOT, timeout=300)
        assert run.returncode == 0, run.stderr
        assert "converted_textures" not in run.stderr and "not found" not in run.stderr, run.stderr
        shots[name] = np.asarray(Image.open(shot).convert("RGB"), float)
    difference = np.abs(shots["textured"] - shots["untextured"]).sum(axis=2)
    assert (difference > 30).sum() > 200, "the texture changes no pixel of the character"


def test_a_clip_named_as_in_the_file_or_as_converted_is_found_the_exact_name_first():
    from engine.gameplay.playable import _name_rank
    assert _name_rank("mixamo_com", "mixamo.com") == _name_rank("mixamo.com", "mixamo_com") == 1
    assert _name_rank("guy_walk", "walk") == 2 and _name_rank("Walk", "walk") == 1 and _name_rank("walk", "walk") == 0
    assert _name_rank("guy_walk", "run") is None
    # (a scene's clip = "jab" beside the sample's own guy_jab and a retargeted jab: the one called jab)
    assert min((_name_rank(n, "jab"), k) for k, n in enumerate(["guy_jab", "jab"]))[1] == 1
