"""The scene as a player meets it: capsules against boxes, steps and ramps; NPCs that steer; a spring-arm
camera; feet on uneven ground; a head that looks; input that does not fight; all checked from the ``--log``."""

from __future__ import annotations

import numpy as np
import pytest

from engine.animation.foot_ik import FootIK
from engine.animation.look_at import LookAt
from engine.gameplay.collision import CollisionWorld, Shape, capsule_distance, capsule_of
from engine.gameplay.input import ClickOrDrag, parse_script
from engine.gameplay.playable import NPC_TINTS, build_scene, frame_record
from game.scenes import SAMPLE_SCENE
from tests.conftest import picture_from_above

STEP = 1 / 60
PLAYER = '[camera]\nyaw = 180\n[[character]]\nrole = "player"\nmodel = "sample"\nposition = [0, 0, 0]\n'


def scene_file(tmp_path, props: str = "", extra: str = "") -> str:
    path = tmp_path / "scene.toml"
    path.write_text(PLAYER + extra + props)
    return str(path)


def prop(kind: str, center, size) -> str:
    return f'[[prop]]\nkind = "{kind}"\ncenter = {list(center)}\nsize = {list(size)}\n'


def run(scene, script: str, seconds: float, npcs: int | None = None):
    game = build_scene(scene, npcs=npcs, script=parse_script(script))
    records = [frame_record(game, first=True)]
    for _ in range(int(round(seconds / STEP))):
        game.scene.advance(STEP)
        records.append(frame_record(game))
    return game, records


def box_overlap(position, radius: float, box: dict) -> float:
    """How far (cm) a capsule at ``position`` reaches into a box, in x/z (0: not at all)."""
    lo, hi = np.array(box["min"])[[0, 2]], np.array(box["max"])[[0, 2]]
    c = np.array(position)[[0, 2]]
    inside = np.all((c > lo) & (c < hi))
    distance = float(np.linalg.norm(c - np.clip(c, lo, hi)))
    return radius + float(np.min(np.concatenate([c - lo, hi - c]))) if inside else max(0.0, radius - distance)


def test_the_capsule_comes_from_the_rig_and_scales_with_it():
    from engine.skinning.sample import load_sample
    data = load_sample().data
    radius, height = capsule_of(data)
    assert height == pytest.approx(float(np.ptp(data.vertices[:, 1])))
    assert 0.08 * height <= radius <= 0.2 * height  # the torso and hips, not the T-pose's arms
    assert capsule_of(data, 2.0) == pytest.approx((2 * radius, 2 * height))


def pushed_into_a_wall(tmp_path):
    """The player held against a box for 2 s: the records and its deepest overlap (cm)."""
    scene = scene_file(tmp_path, prop("box", (0, 50, 150), (200, 100, 40)))
    game, records = run(scene, "hold W 2.0", 2.0)
    box, radius = records[0]["props"][0], records[0]["player"]["radius"]
    return records, radius, max(box_overlap(r["player"]["position"], radius, box) for r in records)


def test_pushed_into_a_prop_for_2_s_the_player_stops_at_its_surface(tmp_path):
    records, radius, overlap = pushed_into_a_wall(tmp_path)
    assert overlap <= 1.0
    last = records[-1]["player"]
    assert last["position"][2] == pytest.approx(130 - radius, abs=1.5)  # at the wall's face, not short of it
    assert last["speed"] < 5.0 and last["blend"]["idle"] > 0.9  # it stands: no walking on the spot


def slid_along_a_wall(tmp_path):
    """Pushed at 45° into a long wall for 3 s: the deepest overlap, the seconds at the wall, the speed along it."""
    scene = scene_file(tmp_path, prop("box", (0, 50, 60), (1200, 100, 40)))
    game, records = run(scene, "hold W+A 3.0", 3.0)
    box, radius = records[0]["props"][0], records[0]["player"]["radius"]
    overlap = max(box_overlap(r["player"]["position"], radius, box) for r in records)
    start = next(k for k, r in enumerate(records) if r["player"]["position"][2] >= 40 - radius - 0.5)
    slid = abs(records[-1]["player"]["position"][0] - records[start]["player"]["position"][0])
    seconds = records[-1]["t"] - records[start]["t"]
    return overlap, seconds, slid / seconds, game.walk_speed


def test_pushed_at_45_degrees_the_player_slides_along_the_surface(tmp_path):
    overlap, seconds, speed, walk = slid_along_a_wall(tmp_path)
    assert overlap <= 1.0
    assert seconds > 1.0 and speed > 0.5 * walk  # along the wall at about cos 45° of the walk


def test_a_step_is_climbed_a_wall_is_not_and_a_steep_ramp_is_a_wall(tmp_path):
    world = CollisionWorld([Shape.of("step", (0, 10, 100), (200, 20, 100)), Shape.of("box", (300, 25, 100), (100, 50, 100)),
                            Shape.of("ramp", (-300, 50, 100), (100, 100, 60))])

    class Owner:
        position = np.zeros(3)
    for x, climbs in ((0.0, True), (300.0, False), (-300.0, False)):
        owner = Owner()
        owner.position = np.array([x, 0.0, 0.0])
        body = world.add_body(owner, 18.0, 178.0)
        for _ in range(50):  # to z = 100: the middle of the step
            owner.position = world.move(body, np.array([0.0, 0.0, 2.0]), STEP)
        world.bodies.remove(body)
        if climbs:
            assert owner.position[1] == pytest.approx(20.0) and owner.position[2] == pytest.approx(100.0)
        else:  # stopped at the face (the box's at z = 50, the ramp's at z = 70)
            face = 50.0 if x > 0 else 70.0
            assert owner.position[1] == 0.0 and owner.position[2] == pytest.approx(face - 18.0, abs=0.5)
    assert world.shapes[2].slope > world.max_slope


def circling_among_npcs(seconds: float = 60.0, scene=SAMPLE_SCENE) -> dict:
    """The player walking and running rings among the sample scene's 8 NPCs: the worst capsule overlap, the
    deepest reach into a prop and the eye's nearest approach to a capsule or a box (cm), and how far they went."""
    circle = "; ".join(f"run-to {x:.0f} {z:.0f} 12" if k % 3 == 2 else f"walk-to {x:.0f} {z:.0f} 12"
                       for k, (x, z) in enumerate(
                           (420 * np.cos(a), 420 * np.sin(a)) for a in np.linspace(0, 8 * np.pi, 17)[1:]))
    game, records = run(scene, circle, seconds)
    props = [p for p in records[0]["props"] if "min" in p and p.get("kind", "box") == "box"]  # (walls)
    out = {"pair": 0.0, "prop": 0.0, "eye": np.inf, "records": records}
    for r in records:
        capsules = [(np.array(r["player"]["position"]), r["player"]["radius"], r["player"]["height"])] + \
                   [(np.array(n["position"]), n["radius"], n["height"]) for n in r["npcs"]]
        eye = np.array(r["camera"]["eye"])
        for i, (a, ra, ha) in enumerate(capsules):
            for b, rb, hb in capsules[i + 1:]:
                if a[1] < b[1] + hb and b[1] < a[1] + ha:
                    out["pair"] = max(out["pair"], ra + rb - float(np.linalg.norm((a - b)[[0, 2]])))
            for box in props:
                out["prop"] = max(out["prop"], box_overlap(a, ra, box))
            out["eye"] = min(out["eye"], float(capsule_distance(eye[None], a, ra, ha)[0]))
        for box in props:
            outside = np.maximum(np.maximum(np.subtract(box["min"], eye), np.subtract(eye, box["max"])), 0)
            inside = np.all((eye >= box["min"]) & (eye <= box["max"]))
            out["eye"] = min(out["eye"], -1.0 if inside else float(np.linalg.norm(outside)))
        out["eye"] = min(out["eye"], float(eye[1]))
    out["travelled"] = sum(np.linalg.norm(np.subtract(b["player"]["position"], a["player"]["position"]))
                           for a, b in zip(records, records[1:], strict=False))
    out["npcs_moved"] = sum(np.linalg.norm(np.subtract(records[-1]["npcs"][k]["position"],
                                                       records[0]["npcs"][k]["position"])) > 30 for k in range(8))
    return out


@pytest.mark.slow
def test_eight_npcs_and_the_player_circling_for_60_s_never_overlap_nor_enter_props_and_the_eye_stays_outside():
    figures = circling_among_npcs(60.0)
    first = figures["records"][0]
    assert len(first["props"]) >= 5 and {g["kind"] for g in first["ground"]} == {"ramp", "step"}
    assert figures["pair"] <= 2.0 and figures["prop"] <= 1.0, (figures["pair"], figures["prop"])
    assert figures["eye"] > 0  # never inside a capsule, a box or the floor
    assert figures["travelled"] > 1500  # it really went round, among them
    assert figures["npcs_moved"] >= 4  # and they wandered


@pytest.mark.slow
def test_with_physics_on_the_same_scene_the_collision_checks_still_hold(tmp_path):
    """The sample scene with physics (every prop a static body, every character a kinematic capsule and a ragdoll):
    the characters still never overlap, never enter a prop, and the eye stays outside, for 60 s."""
    scene = tmp_path / "physics.toml"
    scene.write_text(SAMPLE_SCENE.read_text() + "\n[physics]\ngravity = [0, -981, 0]\n")
    figures = circling_among_npcs(60.0, scene)
    assert figures["records"][-1]["player"]["physics"] == "animated"
    assert figures["pair"] <= 2.0 and figures["prop"] <= 1.0, (figures["pair"], figures["prop"])
    assert figures["eye"] > 0 and figures["travelled"] > 1500 and figures["npcs_moved"] >= 4


def test_npcs_pick_reachable_goals_and_give_up_when_blocked():
    from engine.gameplay.wander import WanderingController
    game = build_scene(SAMPLE_SCENE, npcs=8, script=parse_script("wait 1"))
    for npc in game.npcs:
        brain = npc.get_component(WanderingController)
        for _ in range(20):
            goal = brain.pick_goal()
            if goal is not None:
                assert not any(s.contains_xz(goal[0], goal[2], brain.body.radius) for s in game.world.shapes)
                assert game.world.segment_clear(npc.position, goal, brain.body.radius)


def test_the_spring_arm_shortens_at_a_prop_behind_and_lengthens_back_smoothly(tmp_path):
    scene = scene_file(tmp_path, prop("box", (0, 150, -250), (600, 300, 40)))  # a wall behind the player
    game, records = run(scene, "wait 1; hold W 6", 7.0)
    eye_z = np.array([r["camera"]["eye"][2] for r in records])
    assert np.all(eye_z > -230 + 12 - 1e-6)  # never through the wall: in front of it, by the margin
    arm = np.array([float(np.linalg.norm(np.subtract(r["camera"]["eye"], [r["player"]["position"][0],
                                                                          r["player"]["position"][1] + 90,
                                                                          r["player"]["position"][2]])))
                    for r in records])
    assert arm[30] < 250  # short while the wall is behind
    assert arm[-1] > 500  # back to its length once clear
    assert np.diff(arm).max() < 20  # and not in one jump


def test_a_character_right_behind_the_player_does_not_shorten_the_arm(tmp_path):
    """Characters are masked out of the arm's probe: it passes the one behind the player at its full length."""
    extra = '[[character]]\nrole = "idle"\nmodel = "sample"\nposition = [0, 0, -40]\n'
    scene = scene_file(tmp_path, extra=extra)
    game, records = run(scene, "wait 0.5", 0.5)
    other = game.others[0]
    eye = np.array(records[-1]["camera"]["eye"])
    radius, height = capsule_of(other.data)
    assert capsule_distance(eye[None], other.world_position, radius, height)[0] > 0
    assert game.camera.distance > 0.95 * game.follow.length and game.camera.pitch == pytest.approx(game.follow.pitch)


def test_the_arm_rises_over_a_character_where_the_eye_would_be(tmp_path):
    extra = '[[character]]\nrole = "idle"\nmodel = "sample"\nposition = [0, 0, -509]\nscale = 2.0\n'  # the eye in its chest
    scene = scene_file(tmp_path, extra=extra)
    game, records = run(scene, "wait 0.5", 0.5)
    other = game.others[0]
    eye = np.array(records[-1]["camera"]["eye"])
    radius, height = capsule_of(other.data, 2.0)
    assert capsule_distance(eye[None], other.world_position, radius, height)[0] > 0
    assert game.camera.pitch > game.follow.pitch  # over it, not through it


def over_the_hill(tmp_path, keys: str) -> dict:
    """Walking or running over a 15° ramp, a platform and 20 cm steps down, against the same walk on flat ground:
    the planted foot's largest error in height above the ground under it, its largest drift in one contact
    (cm), the frames it was planted on uneven ground, and the last record."""
    flat = scene_file(tmp_path)
    (tmp_path / "hill").mkdir(exist_ok=True)
    course = prop("ramp", (0, 50, 286.6), (200, 100, 373.2)) + prop("step", (0, 50, 573.2), (200, 100, 200))
    course += "".join(prop("step", (0, top / 2, 698.2 + 50 * k), (200, top, 50)) for k, top in enumerate((80, 60, 40, 20)))
    hill = scene_file(tmp_path / "hill", course)
    script = f"{keys} 0 1100 40"
    _, on_flat = run(flat, script, 14.0)
    game, on_hill = run(hill, script, 14.0)
    heights, skates, contact_frames = [], [], 0
    for side in ("left", "right"):
        flat_y = np.array([r["player"]["feet"][side][1] for r in on_flat])
        hill_y = np.array([r["player"]["feet"][side][1] - r["player"]["feet_ground"][side] for r in on_hill])
        xz = np.array([np.array(r["player"]["feet"][side])[[0, 2]] for r in on_hill])
        uneven = np.array([r["player"]["feet_ground"][side] > 0 or r["player"]["position"][1] > 0 for r in on_hill])
        contact = (flat_y <= np.percentile(flat_y, 20) + 0.5) & uneven  # planted (in the flat walk), heel down
        contact_frames += int(contact.sum())
        heights.append(float(np.abs(hill_y - flat_y)[contact].max()))
        k = 0
        while k < len(contact):  # each contact phase: the foot's drift from where it touched down
            if contact[k]:
                start = k
                while k < len(contact) and contact[k]:
                    k += 1
                skates.append(float(np.linalg.norm(xz[start:k] - xz[start], axis=1).max()))
            k += 1
    return {"height": max(heights), "skate": max(skates), "frames": contact_frames, "last": on_hill[-1],
            "slope": game.world.shapes[0].slope}


@pytest.mark.parametrize("keys", ["walk-to", "run-to"])
def test_on_a_15_degree_ramp_and_over_20_cm_steps_the_contact_foot_keeps_its_height_and_does_not_skate(tmp_path, keys):
    figures = over_the_hill(tmp_path, keys)
    assert figures["slope"] == pytest.approx(15.0, abs=0.01)
    assert figures["frames"] > 60
    assert figures["height"] < 1.0 and figures["skate"] < 2.0, figures
    last = figures["last"]["player"]["position"]
    assert last[2] > 1000 and last[1] == 0.0  # over the top and down the far side


def test_foot_ik_leaves_the_pose_alone_on_flat_ground():
    game, _ = run(SAMPLE_SCENE, "hold W 1.0", 1.0, npcs=0)
    player = game.player
    before = player.pose.trs.copy()
    player.get_component(FootIK).update(STEP)
    assert np.array_equal(player.pose.trs, before) and player.get_component(FootIK).hips_drop == 0.0


def test_look_at_turns_the_head_to_a_target_within_its_limits_and_no_further():
    game = build_scene(SAMPLE_SCENE, npcs=0, script=parse_script("wait 1"))
    player, where = game.player, {"target": None}
    look = player.add_component(LookAt(lambda: where["target"], ease=0.0))
    head = player.skeleton.index("Head")
    for target, expected in (((150.0, 160.0, 200.0), None), ((-300.0, 180.0, -10.0), 70.0)):
        where["target"] = np.array(target)
        game.scene.advance(STEP)
        origin = player.joint_world_matrices()[head, :3, 3]
        wanted = (np.array(target) - origin) / np.linalg.norm(np.array(target) - origin)
        if expected is None:  # within the limits: straight at it
            assert np.degrees(np.arccos(np.clip(look.looking @ wanted, -1, 1))) < 1.0
        else:  # behind to the side: turned as far as the limit
            yaw = np.degrees(np.arctan2(look.looking[0], look.looking[2]))
            assert abs(abs(yaw) - expected) < 1.0


@pytest.mark.slow
def test_an_npc_the_player_comes_near_waves_and_looks_at_the_player():
    game, records = run(SAMPLE_SCENE, "walk-to 390 110 20; wait 2", 10.0)
    npc = min(game.npcs, key=lambda n: np.linalg.norm((n.world_position - game.player.world_position)[[0, 2]]))
    look = npc.get_component(LookAt)
    head = npc.joint_world_matrices()[npc.skeleton.index("Head"), :3, 3]
    to_player = game.player.joint_world_matrices()[game.player.skeleton.index("Head"), :3, 3] - head
    assert look.weight > 0.9
    angle = np.degrees(np.arccos(np.clip(look.looking @ (to_player / np.linalg.norm(to_player)), -1, 1)))
    facing = npc.world_matrix[:3, :3] @ [0, 0, 1]
    ahead = np.degrees(np.arctan2(np.cross(facing, to_player)[1], facing @ to_player))
    assert angle < 2.0 or abs(ahead) > 69.0  # at the player, or as far round as the neck goes
    from engine.gameplay.wander import WanderingController
    assert npc.get_component(WanderingController).waves >= 1


def test_a_drag_is_not_a_click_and_a_click_is():
    pointer = ClickOrDrag()
    pointer.press()
    assert not pointer.drag(2, 1) and pointer.drag(3, 2)  # more than 4 px in all: now a drag
    assert not pointer.release()
    pointer.press()
    pointer.drag(1, 1)
    assert pointer.release()


def test_j_then_e_within_half_a_second_plays_both():
    _, records = run(SAMPLE_SCENE, "tap J; wait 0.3; tap E; wait 4", 4.5, npcs=0)
    playing = [r["player"]["upper"] for r in records]
    changes = [a for a, b in zip(playing, [None, *playing], strict=False) if a != b and a is not None]
    assert changes == ["jab", "wave"]


def test_walk_to_stops_within_20_cm_and_an_unreachable_goal_is_given_up(tmp_path):
    game, records = run(SAMPLE_SCENE, "walk-to 120 -260 20; run-to -300 60 20", 20.0, npcs=0)
    events = [e for r in records for e in r["events"] if e in ("arrived", "gave_up")]
    assert events == ["arrived", "arrived"]
    arrived = [r for r in records if "arrived" in r["events"]]
    for record, goal in zip(arrived, ((120, -260), (-300, 60)), strict=True):
        assert np.linalg.norm(np.subtract(np.array(record["player"]["position"])[[0, 2]], goal)) < 20.0
    scene = scene_file(tmp_path, prop("box", (0, 50, 300), (200, 100, 200)))  # the goal is inside a box
    _, records = run(scene, "walk-to 0 300 3; wait 1", 4.5)
    assert [e for r in records for e in r["events"] if e in ("arrived", "gave_up")] == ["gave_up"]
    assert records[-1]["player"]["speed"] == 0.0


def test_the_log_has_what_checks_the_scene_from_outside():
    _, records = run(SAMPLE_SCENE, "hold W 0.2", 0.2)
    first, later = records[0], records[-1]
    assert set(first) >= {"t", "player", "npcs", "camera", "events", "props", "ground"}
    assert "props" not in later and "ground" not in later
    assert set(later["player"]) >= {"position", "speed", "blend", "layer", "feet", "radius", "height", "feet_ground",
                                    "upper"}
    assert len(later["npcs"]) == 8 and set(later["npcs"][0]) == {"position", "radius", "height"}
    assert len(later["camera"]["eye"]) == 3 and all(set(p) == {"min", "max"} for p in first["props"])


def test_each_npc_has_its_own_tint_and_the_player_its_own_colours():
    game = build_scene(SAMPLE_SCENE, npcs=8, script=parse_script("wait 1"))
    tints = [game.tints[id(n)] for n in game.npcs]
    assert len(set(tints)) == 8 and set(tints) <= set(NPC_TINTS) and id(game.player) not in game.tints


if __name__ == "__main__":  # the README's table of measured figures: python -m tests.test_collision
    import tempfile
    import time
    from pathlib import Path
    folder = Path(tempfile.mkdtemp())  # (a script, not a test: its scratch folder is removed at the end)
    for name in ("a", "b"):
        (folder / name).mkdir()
    import sys

    def stage(text: str) -> None:  # (a word before each part: the whole run takes a minute or two)
        print(f"measuring: {text}", file=sys.stderr, flush=True)
    stage("the player held against a box for 2 s")
    _, _, wall = pushed_into_a_wall(folder / "a")
    stage("the player pushed at 45° into a wall")
    overlap, _, along, walk = slid_along_a_wall(folder / "b")
    stage("60 s of game time among 8 NPCs (the longest part)")
    crowd = circling_among_npcs(60.0)
    rows = [("held against a box for 2 s: deepest overlap", f"{wall:.2f} cm", "≤ 1 cm"),
            ("pushed at 45° into a wall: deepest overlap; speed along it", f"{overlap:.2f} cm; {along:.0f} cm/s "
             f"({along / walk:.2f} of the walk)", "≤ 1 cm; slides"),
            ("60 s among 8 NPCs: worst overlap of two capsules", f"{crowd['pair']:.2f} cm", "≤ 2 cm"),
            ("60 s among 8 NPCs: deepest reach into a prop", f"{crowd['prop']:.2f} cm", "≤ 1 cm (none)"),
            ("60 s among 8 NPCs: the eye's nearest approach to a capsule, a box or the floor", f"{crowd['eye']:.1f} cm",
             "> 0 (outside)")]
    for keys in ("walk-to", "run-to"):
        stage(f"over the ramp and the steps ({keys})")
        (folder / keys).mkdir()
        hill = over_the_hill(folder / keys, keys)
        gait = "walking" if keys == "walk-to" else "running"
        rows.append((f"15° ramp, 20 cm steps, {gait}: planted ankle's height error; its drift",
                     f"{hill['height']:.3f} cm; {hill['skate']:.3f} cm", "< 1 cm; < 2 cm"))
    stage("the sample scene's update, 360 steps")
    game = build_scene(SAMPLE_SCENE, script=parse_script("hold W 3; hold A 3"))
    start = time.perf_counter()
    for _ in range(360):
        game.scene.advance(STEP)
    rows.append(("update of the sample scene (9 characters), per 60 Hz step",
                 f"{(time.perf_counter() - start) / 360 * 1000:.2f} ms", "(a benchmark)"))
    print("| measured | figure | asked |\n| --- | --- | --- |")
    for row in rows:
        print("| " + " | ".join(row) + " |")
    import shutil
    shutil.rmtree(folder)


@pytest.mark.render
def test_in_a_screenshot_the_player_has_its_gold_disc_and_the_npcs_their_colours():
    from engine.rendering.context import headless_context
    window = headless_context()
    try:
        game = build_scene(SAMPLE_SCENE, npcs=8, script=parse_script("wait 1"))
        view, image = picture_from_above(game, pitch=55.0, length=1300.0, steps=30, size=(480, 360), step=STEP)

        def gold(point) -> int:
            x, y = (int(v) for v in view.pixel_of(point, (480, 360)))
            patch = image[max(y - 10, 0):y + 10, max(x - 14, 0):x + 14]
            return int(((patch[..., 0] > 150) & (patch[..., 1] > 110) & (patch[..., 2] < 90) &
                        (patch[..., 0] - patch[..., 2] > 90)).sum())
        feet = game.player.world_position
        assert gold(feet + [22, 0, 0]) + gold(feet - [22, 0, 0]) > 10  # the disc shows either side of the feet
        assert all(gold(n.world_position + [22, 0, 0]) + gold(n.world_position - [22, 0, 0]) == 0 for n in game.npcs)
        chests = [image[tuple(int(v) for v in view.pixel_of(n.world_position + [0, 120, 0], (480, 360))[::-1])]
                  for n in game.npcs[:4]]
        assert len({tuple(c // 24) for c in chests}) >= 3  # told apart by colour
    finally:
        window.close()


def foot_ups(game) -> np.ndarray:
    """(L,3) each leg's foot's up: straight up as it stood in the bind pose, turned as its ankle is now."""
    from engine.animation.foot_ik import FootIK
    from engine.animation.ik import orthonormal
    player = game.player
    world, bind = player.computed_pose().world, player.skeleton.bind_world
    return np.array([orthonormal(world[a, :3, :3]) @ orthonormal(bind[a, :3, :3]).T @ [0.0, 1.0, 0.0]
                     for _, _, a in player.get_component(FootIK).legs])


def degrees_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    cos = np.sum(a * b, axis=-1) / (np.linalg.norm(a, axis=-1) * np.linalg.norm(b, axis=-1))
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


@pytest.mark.slow
def test_standing_on_a_15_degree_ramp_each_planted_foot_is_turned_to_it_and_on_the_flat_top_it_is_not(tmp_path):
    """The player walks up to the middle of a ramp and stands: each foot is turned from how it stands on flat ground
    by the ramp's own 15° (the turn from straight up to the ramp's normal); on the level top past it, not at all."""
    from engine.animation.ik import rotate, rotation_between
    ramp = prop("ramp", (0, 50, 286.6), (200, 100, 373.2)) + prop("step", (0, 50, 673.2), (200, 100, 400))
    (tmp_path / "flat").mkdir()
    flat, _ = run(scene_file(tmp_path / "flat"), "walk-to 0 290 40; wait 3", 9.0)
    hill, _ = run(scene_file(tmp_path, ramp), "walk-to 0 290 40; wait 3", 9.0)
    assert 250 < hill.player.world_position[2] < 330 and hill.player.world_position[1] > 40  # standing on the ramp
    normal = np.array([0.0, np.cos(np.radians(15.0)), -np.sin(np.radians(15.0))])  # rising along +z
    expected = rotate(rotation_between(np.array([0.0, 1.0, 0.0]), normal), foot_ups(flat))
    assert degrees_between(foot_ups(hill), foot_ups(flat)).min() > 13.0  # turned by about the slope ...
    assert degrees_between(foot_ups(hill), expected).max() < 2.0, degrees_between(foot_ups(hill), expected)  # ... to it
    top, _ = run(scene_file(tmp_path, ramp), "walk-to 0 650 40; wait 3", 12.0)
    assert top.player.world_position[1] == pytest.approx(100.0)
    assert degrees_between(foot_ups(top), foot_ups(flat)).max() < 0.5  # level ground: the clip's own feet


def test_a_foot_is_turned_no_further_than_the_ankle_allows():
    """On a 40° slope (a made-up ground function), the foot turns by the ankle's limit, 30°, not 40°."""
    from engine.animation.foot_ik import FootIK
    from engine.skinning.sample import load_sample
    steep = np.tan(np.radians(40.0))
    guy = load_sample()
    legs = [(guy.skeleton.index(f"{side}UpLeg"), guy.skeleton.index(f"{side}Leg"), guy.skeleton.index(f"{side}Foot"))
            for side in ("Left", "Right")]
    foot = FootIK(lambda x, z, feet: float(z * steep), legs)
    guy.add_component(foot)
    guy.animator.apply_pose()
    foot.update(1 / 60)
    assert foot.tilt == pytest.approx([30.0, 30.0])
    assert np.allclose(foot.ground_normal(0.0, 0.0, 0.0), [0.0, np.cos(np.radians(40)), -np.sin(np.radians(40))])


def _reachable_in_numpy(world: CollisionWorld, here: np.ndarray, point: np.ndarray, r: float) -> bool:
    """A wanderer's test of a goal, as it was written over the world's own methods (the compiled one's reference)."""
    if np.any(np.abs(point[[0, 2]]) > np.array(world.half_size) - r - 20.0):
        return False
    if any(shape.contains_xz(point[0], point[2], r + 20.0) for shape in world.shapes):
        return False
    return world.segment_clear(here, point, r + 5.0, float(here[1]))


def test_the_compiled_test_of_a_wanderers_goal_is_the_worlds_own():
    """Open floor, clear of the shapes, reached by a straight way no wall blocks: compiled, on random worlds of boxes,
    steps and ramps, from the ground and from on top of a box, the same answer as the world's methods."""
    from engine.gameplay.movement_kernels import open_way
    rng = np.random.default_rng(7)
    answers = []
    for _ in range(60):
        shapes = []
        for _ in range(rng.integers(0, 6)):
            kind = str(rng.choice(["box", "step", "ramp"]))
            height = {"box": 90.0, "step": 20.0, "ramp": 60.0}[kind]
            size = rng.uniform(40, 300, 3)
            size[1] = height
            shapes.append(Shape.of(kind, (rng.uniform(-600, 600), height / 2, rng.uniform(-600, 600)), size))
        world = CollisionWorld(shapes=shapes, half_size=(800.0, 700.0))
        arrays = world._arrays()[:5]
        for _ in range(20):
            here = np.array([rng.uniform(-800, 800), float(rng.choice([0.0, 20.0, 90.0])), rng.uniform(-700, 700)])
            point = np.array([rng.uniform(-900, 900), 0.0, rng.uniform(-800, 800)])
            r = float(rng.uniform(20, 60))
            got = open_way(point[0], point[2], here[0], here[2], here[1], r, 800.0, 700.0, *arrays,
                           float(world.step_height))
            expected = _reachable_in_numpy(world, here, point, r)
            assert got == expected, (here, point, r)
            answers.append(got)
    assert 0.1 < np.mean(answers) < 0.9  # (both answers were asked for)
