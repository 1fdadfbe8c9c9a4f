"""Systems over arrays: each system's batch gives, step for step, what its components give stepped one by one (the
reference, ``Scene.batched = False``), on random scenes, including characters that enter and leave a batch mid-run;
a user's component that raises is reported once and taken off while the rest goes on."""

from __future__ import annotations

import copy
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from engine.gameplay.controller import CharacterController
from engine.gameplay.input import parse_script
from engine.gameplay.playable import build_scene
from engine.gameplay.scene_file import read_scene
from engine.gameplay.wander import WanderingController
from engine.scene import Component, GameObject, Scene
from engine.scene.rows import RowComponent, RowField, Rows

CM = 1e-5  # the agreement asked for, in cm

SCRIPTS = ["hold W 1.5", "hold W+Shift 0.8; hold D 0.6", "walk-to 300 -200; wait 0.5", "hold A+W 1.0; tap J",
           "wait 1.5"]


def scene_text(seed: int, npcs: int, props: list[tuple[str, float, float, float]], ring: float) -> str:
    lines = [f"[scene]\nseed = {seed}\n", "[[character]]\nrole = \"player\"\nmodel = \"sample\"\n",
             f"[[crowd]]\nrole = \"npc\"\nmodel = \"sample\"\ncount = {npcs}\nring = [{ring}, {ring + 120}]\n"
             "radius = 300\n"]
    for kind, x, z, size in props:
        height = {"box": 90.0, "step": 20.0, "ramp": 60.0}[kind]
        lines.append(f"[[prop]]\nkind = \"{kind}\"\ncenter = [{x}, {height / 2}, {z}]\n"
                     f"size = [{size}, {height}, {size * 1.5}]\n")
    return "\n".join(lines)


def read_scene_text(text: str):
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "scene.toml"
        path.write_text(text)
        return read_scene(path)


def twin_scenes(text: str, script: str):
    """The same scene twice: stepped by the systems, and stepped one component at a time."""
    batched = build_scene(read_scene_text(text), script=parse_script(script))
    alone = build_scene(read_scene_text(text), script=parse_script(script))
    alone.scene.batched = False
    return batched, alone


def assert_same(a, b, step: int) -> None:
    from engine.animation.foot_ik import FootIK
    for x, y in zip(a.characters, b.characters, strict=True):
        np.testing.assert_allclose(x.world_position, y.world_position, rtol=0, atol=CM, err_msg=f"step {step}")
        np.testing.assert_allclose(x.computed_pose().world[:, :3, 3], y.computed_pose().world[:, :3, 3], rtol=0,
                                   atol=CM, err_msg=f"{x.name}'s joints, step {step}")
        p, q = x.animator, y.animator  # (the clock and the blend space's phase, kept in the batch's rows or not)
        assert p.time == pytest.approx(q.time, abs=1e-12), f"{x.name}'s clock, step {step}"
        if p.locomotion is not None:
            assert p.locomotion.phase == pytest.approx(q.locomotion.phase, abs=1e-12), f"{x.name}'s phase, step {step}"
        p, q = x.get_component(FootIK), y.get_component(FootIK)  # (what the feet did: the log's fields)
        for name in ("ground_under", "hips_drop", "tilt"):
            np.testing.assert_allclose(getattr(p, name), getattr(q, name), rtol=0, atol=CM,
                                       err_msg=f"{x.name}'s {name}, step {step}")


props = st.lists(st.tuples(st.sampled_from(["box", "step", "ramp"]), st.floats(-700, 700), st.floats(-700, 700),
                           st.floats(40, 160)), max_size=6)


@pytest.mark.slow  # (the fixed scenes below hold the movement to its reference in the everyday run)
@settings(max_examples=6, deadline=None, database=None)
@given(seed=st.integers(0, 10_000), npcs=st.integers(1, 24), props=props, ring=st.floats(80, 500),
       script=st.sampled_from(SCRIPTS))
def test_the_movement_system_moves_every_controller_as_each_moves_alone(seed, npcs, props, ring, script):
    a, b = twin_scenes(scene_text(seed, npcs, props, ring), script)
    for _ in range(90):
        a.scene.update(1 / 60)
        b.scene.update(1 / 60)
    assert_same(a, b, 90)
    for x, y in zip(a.npcs, b.npcs, strict=True):
        p, q = x.get_component(WanderingController), y.get_component(WanderingController)
        assert (p.goal is None) == (q.goal is None) and p.waves == q.waves
        assert p.wait == pytest.approx(q.wait, abs=1e-12) and p.heading == pytest.approx(q.heading, abs=1e-9)


class Tag(Component):
    """A user's component: counts its updates."""

    def __init__(self):
        self.updates = 0

    def update(self, dt: float) -> None:
        self.updates += 1


def test_characters_entering_and_leaving_the_batch_keep_their_state():
    """A component added and removed, a controller disabled and enabled again, an NPC taken out of the scene and put
    back, a crossfade into a clip and back to the blend space, a clip the batch does not hold, a layer triggered, an
    NPC set down inside a box (and pushed out past where the grid had it): the systems look at the scene again, and
    the batch still gives the reference's steps."""
    text = scene_text(3, 10, [("box", 200.0, -150.0, 90.0), ("ramp", -300.0, 200.0, 120.0)], 150.0)
    a, b = twin_scenes(text, "hold W 1.0; hold D 1.0; hold W 1.0")
    from engine.gameplay.movement import MovementSystem
    movement = next(s for s in a.scene.systems if isinstance(s, MovementSystem))
    one_by_one = []
    movement.step_each = lambda members, dt: one_by_one.append(len(members))  # (the batch steps a disabled one's
    # neighbours too: never the per-object reference)
    for step in range(180):
        for game in (a, b):
            if step == 20:
                game.npcs[2].add_component(Tag())
            if step == 50:
                game.npcs[2].remove_component(game.npcs[2].get_component(Tag))
            if step == 70:
                game.npcs[4].get_component(WanderingController).enabled = False
            if step == 100:
                game.npcs[4].get_component(WanderingController).enabled = True
            if step == 110:
                game.scene.root.remove_child(game.npcs[6])
            if step == 130:
                game.scene.add(game.npcs[6])
            if step == 40:  # a crossfade out of the blend space into a clip, and back
                game.npcs[1].animator.play("wave", fade=0.3)
            if step == 90:
                game.npcs[1].animator.play(None, fade=0.3)
            if step == 60:  # a clip that is not the data's: posed by its own Animator, beside the batch
                animator = game.npcs[3].animator
                animator.clips["own"] = copy.copy(animator.clips["jab"])
                animator.play("own", fade=0.2)
            if step == 75:
                game.npcs[5].animator.trigger("upper", "jab")  # the upper-body layer over the walk
            if step == 140:  # set down inside the box: pushed out through its side, further than the grid allows for
                game.npcs[7].position = (200.0, 0.0, -150.0)
                game.npcs[8].position = (200.0, 0.0, -95.0)
        a.scene.update(1 / 60)
        b.scene.update(1 / 60)
        if step % 30 == 29:
            assert_same(a, b, step)
    assert a.npcs[6].get_component(WanderingController).system is not None  # back in the batch
    assert one_by_one == []


def test_a_sweep_among_its_close_neighbours_only_moves_as_one_among_all():
    """Thirty NPCs among props, ten of them set down in a heap and five inside a box, one thrown up: they push each
    other and are pushed out. Each sweep tests only the capsules and props it could touch (within ``close_margin`` of its move),
    and is made again with all of them when it is pushed farther: the same steps as the reference, and as a batch
    that always makes them again."""
    from engine.gameplay.movement import MovementSystem
    text = scene_text(11, 30, [("box", 120.0, 0.0, 80.0), ("step", -100.0, 60.0, 60.0), ("ramp", 0.0, -150.0, 90.0)],
                      90.0)
    a, b = twin_scenes(text, "hold W 1.0; hold A 1.0")
    c = build_scene(read_scene_text(text), script=parse_script("hold W 1.0; hold A 1.0"))
    system = next(s for s in c.scene.systems if isinstance(s, MovementSystem))
    system.close_margin = 0.0  # (every sweep goes farther than this: each made again with every neighbour)
    for step in range(120):
        for game in (a, b, c):
            if step in (10, 70):
                for k in range(10):
                    game.npcs[k].position = (150.0 + 4.0 * k, 0.0, 40.0 - 3.0 * k)
            if step == 40:
                for k in range(10, 15):
                    game.npcs[k].position = (120.0 + 5.0 * (k - 10), 0.0, 10.0)
            if step == 72:  # set on top of the step: level feet over raised ground (ground_under is its top)
                game.npcs[25].position = (-100.0, 20.0, 60.0)
            if step == 55:  # a body's state set from outside (a jump): the batch reads it, not its own copy
                body = game.npcs[20].get_component(WanderingController).body
                body.vertical_speed, body.grounded = 300.0, False
            game.scene.update(1 / 60)
        if step % 40 == 39:
            assert_same(a, b, step)
            assert_same(c, b, step)


def test_a_clip_played_or_a_layer_triggered_with_nothing_else_changing_leaves_the_quiet_batch():
    """The animation batch lists the Animators that play their blend space alone only when what one plays changes:
    a clip played (with and without a crossfade), a layer triggered and an Animator disabled, each on its own step,
    are each seen at once (the batch against the reference)."""
    a, b = twin_scenes(scene_text(5, 6, [], 300.0), "hold W 2.0")
    for step in range(100):
        for game in (a, b):
            if step == 10:
                game.npcs[1].animator.play("wave")
            if step == 30:
                game.npcs[2].animator.play("wave", fade=0.2)
            if step == 50:
                game.npcs[3].animator.trigger("upper", "jab")
            if step == 70:
                game.npcs[4].animator.enabled = False
            if step == 85:
                game.npcs[4].animator.enabled = True
        a.scene.update(1 / 60)
        b.scene.update(1 / 60)
        if step % 5 == 4:
            assert_same(a, b, step)


def test_a_controller_keeps_its_numbers_in_and_out_of_the_systems_rows():
    game = build_scene(read_scene_text(scene_text(1, 3, [], 200.0)), script=parse_script("hold W 1"))
    for _ in range(30):
        game.scene.update(1 / 60)
    controller = game.player.get_component(CharacterController)
    assert controller.system is not None and controller._rows is controller.system.rows
    velocity, heading = controller.velocity.copy(), controller.heading
    assert np.linalg.norm(velocity) > 10.0  # it walked
    game.scene.root.remove_child(game.player)
    game.scene.update(1 / 60)  # the system lets it go: its own rows again, with its numbers
    assert controller.system is None and controller._rows is not game.scene.systems[0].rows
    np.testing.assert_array_equal(controller.velocity, velocity)
    assert controller.heading == heading


def test_rows_hold_each_components_fields():
    class Spin(RowComponent, Component):
        rate = RowField()
        axis = RowField((3,))

        def __init__(self, rate):
            self._own_rows()
            self.rate, self.axis = rate, (0.0, 1.0, 0.0)

    spins = [Spin(float(k)) for k in range(5)]
    shared = Rows({"rate": ((), np.float64), "axis": ((3,), np.float64)})
    for spin in spins:
        spin.move_to(shared)
    np.testing.assert_array_equal(shared.rate, [0, 1, 2, 3, 4])
    shared.rate[:] *= 2  # the system writes all at once; each component reads its own
    assert spins[3].rate == 6.0 and isinstance(spins[3].rate, float)
    spins[1].axis[0] = 5.0  # a view into the shared rows
    assert shared.axis[1, 0] == 5.0
    spins[2].move_home()
    shared.rate[2] = -1.0
    assert spins[2].rate == 4.0


class Broken(Component):
    def update(self, dt: float) -> None:
        raise ValueError("this is a user's bug")


def test_a_users_component_that_raises_is_reported_once_and_taken_off(capsys):
    scene = Scene()
    good, bad = scene.add(GameObject("good")), scene.add(GameObject("lamp"))
    tag = good.add_component(Tag())
    bad.add_component(Broken())
    for _ in range(5):
        scene.advance(1 / 60)
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "lamp: component Broken raised ValueError: this is a user's bug; taken off the object" in err
    assert tag.updates == 5 and not bad.components


def test_the_foot_look_and_skin_systems_give_each_characters_own_pose_and_vertices():
    """A walk over the ramp and the steps near the NPCs (the foot IK and the looks at work): every joint and every
    skinned vertex as each character gives them on its own, after the draws too."""
    text = scene_text(5, 12, [("ramp", 0.0, 300.0, 200.0), ("step", 250.0, 150.0, 120.0)], 120.0)
    a, b = twin_scenes(text, "hold W 2.0; hold D 0.8; hold W+Shift 1.0")
    worked = {"feet": 0, "looks": 0}
    from engine.animation.foot_ik import FootIK
    from engine.animation.look_at import LookAt
    for step in range(230):
        a.scene.update(1 / 60)
        b.scene.update(1 / 60)
        worked["feet"] += sum(c.get_component(FootIK).hips_drop > 0 for c in a.characters)
        worked["looks"] += sum(c.get_component(LookAt).weight > 0 for c in a.characters)
        if step % 23 == 0:
            a.scene.draw()
            b.scene.draw()
            assert_same(a, b, step)
            for x, y in zip(a.characters, b.characters, strict=True):
                np.testing.assert_allclose(x.vertices, y.vertices, rtol=0, atol=CM)
    assert worked["feet"] > 0 and worked["looks"] > 0  # the systems had something to do


def test_a_crowd_too_big_for_memory_is_refused_in_one_line():
    from engine.errors import EngineError
    from engine.gameplay.crowd_layout import check_memory
    with pytest.raises(EngineError) as caught:
        check_memory("--npcs 90000", 90_000, 5211, 41, free=8 * 10**9)
    line = str(caught.value)
    assert "\n" not in line and line.startswith("--npcs 90000: 90,000 characters would take") and "GB free" in line
    check_memory("--npcs 100", 100, 5211, 41, free=8 * 10**9)  # fits


def test_a_big_crowd_stands_on_rings_apart_and_eight_stand_as_they_always_did():
    from engine.gameplay.crowd_layout import crowd_homes
    eight = crowd_homes(8, 450.0, 600.0, 0.3, 1600.0)
    angles = 2 * np.pi * np.arange(8) / 8 + 0.3
    radii = np.where(np.arange(8) % 2, 600.0, 450.0)
    np.testing.assert_allclose(eight[:, [0, 2]], np.column_stack([np.cos(angles), np.sin(angles)]) * radii[:, None])
    many = crowd_homes(1000, 450.0, 600.0, 0.3, 1600.0)
    assert len(many) == 1000 and np.abs(many[:, [0, 2]]).max() < 1500.0
    gaps = np.linalg.norm(many[:, None, [0, 2]] - many[None, :, [0, 2]], axis=2) + np.eye(1000) * 1e9
    assert gaps.min() > 30.0  # no two homes on top of each other


def clamped_in_numpy(look_at, direction: np.ndarray, facing: np.ndarray) -> np.ndarray:
    """``direction`` within the yaw and pitch limits about the body's ``facing`` (unit, horizontal), in numpy."""
    right = np.array([facing[2], 0.0, -facing[0]])
    flat = float(np.hypot(np.dot(direction, facing), np.dot(direction, right)))
    yaw = np.degrees(np.arctan2(np.dot(direction, right), np.dot(direction, facing)))
    pitch = np.degrees(np.arctan2(direction[1], flat))
    yaw = np.radians(np.clip(yaw, -look_at.yaw_limit, look_at.yaw_limit))
    pitch = np.radians(np.clip(pitch, -look_at.pitch_limit, look_at.pitch_limit))
    return (facing * np.cos(yaw) + right * np.sin(yaw)) * np.cos(pitch) + np.array([0.0, np.sin(pitch), 0.0])


def look_turn_in_numpy(look_at, pose, root, target, weight):
    """The look turn as numpy steps, one joint at a time (the reference :func:`look_turn` is held to)."""
    from engine.animation.ik import orthonormal, rotation_between
    from engine.maths import matrix_to_quat, quat_to_matrix, slerp
    identity = np.array([0.0, 0.0, 0.0, 1.0])
    joints = look_at._joints()
    world = {j: orthonormal(pose.world[j, :3, :3]) for j in joints}
    look = world[joints[-1]] @ look_at.forward_in_head
    facing = root[:3, :3] @ np.array([0.0, 0.0, 1.0])
    facing = np.array([facing[0], 0.0, facing[2]]) / np.linalg.norm([facing[0], facing[2]])
    wanted = clamped_in_numpy(look_at, target - pose.world[joints[-1], :3, 3], facing)
    turn = slerp(identity, rotation_between(look, wanted), weight)
    new = {j: quat_to_matrix(slerp(identity, turn, s)) @ world[j] for j, s in zip(joints, look_at.shares, strict=False)}
    out = []
    for j in joints:
        parent = int(pose.parents[j])
        above = new.get(parent, orthonormal(pose.world[parent, :3, :3]) if parent >= 0 else orthonormal(root[:3, :3]))
        out.append(above.T @ new[j])
    return matrix_to_quat(np.array(out))


@settings(max_examples=40, deadline=None, database=None)
@given(target=st.tuples(st.floats(-500, 500), st.floats(-100, 400), st.floats(-500, 500)), weight=st.floats(0.01, 1),
       frame=st.integers(0, 20), heading=st.floats(-180, 180))
def test_the_compiled_look_turn_is_the_numpy_steps(target, weight, frame, heading):
    from engine.animation.look_at import LookAt
    from engine.animation.look_kernels import look_turn
    from engine.maths.rotation import axis_quat
    from engine.skinning.sample import load_sample
    guy = _sample_guy(load_sample)
    guy.rotation = axis_quat(1, np.radians(heading))
    guy.animator.seek(frame=frame)
    guy.animator.apply_pose()
    look = LookAt(lambda: None)
    look.owner = guy
    pose, root = guy.computed_pose(), guy.world_matrix
    joints = look._joints()
    got = np.empty((len(joints), 4))
    look_turn(pose.world, np.ascontiguousarray(root), pose.parents, np.array(joints, np.int64),
              np.array(look.shares, float), look.forward_in_head, np.array(target, float), True, weight,
              look.yaw_limit, look.pitch_limit, got)
    np.testing.assert_allclose(got, look_turn_in_numpy(look, pose, root, np.array(target, float), weight), atol=1e-9)


@settings(max_examples=40, deadline=None, database=None)
@given(target=st.tuples(st.floats(-60, 60), st.floats(-20, 60), st.floats(-60, 60)),
       pole=st.tuples(st.floats(-200, 200), st.floats(-200, 200), st.floats(-200, 200)),
       slope=st.tuples(st.floats(-0.6, 0.6), st.floats(-0.6, 0.6)), angle=st.floats(0.01, 30), frame=st.integers(0, 20),
       heading=st.floats(-180, 180), leg=st.sampled_from(["Left", "Right"]))
def test_the_compiled_foot_placement_is_the_numpy_steps(target, pole, slope, angle, frame, heading, leg):
    """A leg's two-bone solve and a foot's turn to the slope, compiled, against the numpy steps FootIK used to take
    (the IK module's :func:`two_bone_rotations` and :func:`chain_locals`; the slope's turn in numpy)."""
    from engine.animation.foot_kernels import ground_turn, two_bone_chain
    from engine.animation.ik import chain_locals, orthonormal, rotation_between, two_bone_rotations
    from engine.maths import matrix_to_quat, quat_to_matrix
    from engine.maths.rotation import axis_quat
    from engine.skinning.sample import load_sample
    guy = _sample_guy(load_sample)
    guy.rotation = axis_quat(1, np.radians(heading))
    guy.animator.seek(frame=frame)
    guy.animator.apply_pose()
    pose, root = guy.computed_pose(), np.ascontiguousarray(guy.world_matrix)
    hip, knee, ankle = (guy.skeleton.index(f"{leg}{part}") for part in ("UpLeg", "Leg", "Foot"))
    world = pose.world
    aim = world[ankle, :3, 3] + np.array(target)
    hint = world[knee, :3, 3] + np.array(pole)
    q_root, q_middle = two_bone_rotations(world[hip, :3, 3], world[knee, :3, 3], world[ankle, :3, 3], aim, hint)
    above = world[pose.parents[hip], :3, :3]
    expected = np.array(chain_locals(above, world[hip, :3, :3], world[knee, :3, :3], world[ankle, :3, :3], q_root,
                                     q_middle))
    got = np.empty((3, 4))
    two_bone_chain(world, pose.parents, hip, knee, ankle, aim, hint, root, got)
    np.testing.assert_allclose(got, expected, atol=1e-9)
    assume(np.hypot(*slope) > 1e-3)  # (level ground: FootIK turns no foot)
    normal = np.array([-slope[0], 1.0, -slope[1]]) / np.linalg.norm([slope[0], 1.0, slope[1]])
    turn = rotation_between(np.array([0.0, 1.0, 0.0]), normal)
    axis = turn[:3] / np.linalg.norm(turn[:3])
    half = np.radians(angle) / 2.0
    tilt = np.concatenate([axis * np.sin(half), [np.cos(half)]])
    parent = orthonormal(world[pose.parents[ankle], :3, :3])
    expected = matrix_to_quat(parent.T @ quat_to_matrix(tilt) @ orthonormal(world[ankle, :3, :3]))
    got = np.empty(4)
    ground_turn(world, pose.parents, root, ankle, normal, angle, got)
    np.testing.assert_allclose(got, expected, atol=1e-9)


_GUY = []


def _sample_guy(load):
    if not _GUY:
        _GUY.append(load())
    return _GUY[0]


@pytest.mark.slow
def test_twenty_seconds_of_the_sample_scene_with_200_npcs():
    """No two capsules overlap by more than 2 cm, the camera's eye is never inside anything, and every character's
    lower foot is on the ground under it (within 2 cm) whenever it stands still."""
    from game.scenes import SAMPLE_SCENE
    game = build_scene(SAMPLE_SCENE, npcs=200, script=parse_script("hold W 4; hold D 2; hold W+Shift 4; hold A 3; "
                                                                   "hold W 7"))
    world, worst, eye_inside, off_ground = game.world, 0.0, 0, []
    feet = {id(c): [j for j, name in enumerate(c.skeleton.names) if name in ("LeftFoot", "RightFoot")]
            for c in game.characters}
    for step in range(20 * 60):
        game.scene.update(1 / 60)
        if step % 15:
            continue
        where = np.array([b.position for b in world.bodies])
        radius = np.array([b.radius for b in world.bodies])
        gaps = np.linalg.norm(where[:, None, [0, 2]] - where[None, :, [0, 2]], axis=2)
        overlap = radius[:, None] + radius[None, :] - gaps - np.eye(len(where)) * 1e9
        worst = max(worst, float(overlap.max()))
        eye_inside += int(world.inside(game.camera.eye[None], 0.0)[0])
        for character in game.characters:
            if character.animator.parameters["speed"] > 0:
                continue
            ankles = character.computed_pose().world[feet[id(character)], :3, 3]
            low = ankles[np.argmin(ankles[:, 1])]
            floor = float(character.world_position[1])
            ground = world.ground_height(low[0], low[2], floor)
            off_ground.append((abs(ground - floor), low[1] - ground))  # stands on that ground; the ankle above it
    assert worst <= 2.0, f"capsules overlap by {worst:.2f} cm"
    assert eye_inside == 0
    level, ankle = np.array(off_ground).T
    assert len(level) > 100 and level.max() <= 2.0 and 0.0 <= ankle.min() and ankle.max() <= 20.0


def test_profile_without_headless_says_what_it_needs():
    import subprocess
    import sys

    from tests.conftest import ROOT
    run = subprocess.run([sys.executable, "-m", "game", "--profile"], capture_output=True, text=True, cwd=ROOT,
                         timeout=120)
    assert run.returncode != 0
    assert run.stderr.strip() == ("error: --profile times a headless run: add --headless (a window's frames wait for "
                                  "the display)")


def test_the_palette_batch_skins_into_the_buffer_its_characters_are_drawn_from():
    """On the palette path the scene's NPCs are blended straight into one mapped GL buffer, each drawn from its row:
    nothing is copied a frame, and the picture is the one each character's own upload draws, pixel for pixel, also
    after the batch hands them their own arrays again."""
    from engine.gameplay.playable import attach_view
    from engine.rendering.context import headless_context
    from engine.rendering.mapped_buffer import buffer_storage_available
    from engine.rendering.offscreen import Offscreen
    from game.scenes import SAMPLE_SCENE
    window = headless_context()
    try:
        if not buffer_storage_available():
            pytest.skip("this driver cannot map a buffer persistently (each character uploads its own)")
        pictures = {}
        for shared in (True, False):
            game = build_scene(SAMPLE_SCENE, npcs=8, script=parse_script("hold W 2"))
            view = attach_view(game)
            if not shared:
                view.skin_system.use_storage(None)
            target = Offscreen(240, 180)
            game.camera.aspect = 240 / 180
            shots = []
            for step in range(40):
                if shared and step == 30:  # (the batch's array back to ordinary ones mid-run: own buffers again)
                    view.skin_system.use_storage(None)
                game.scene.advance(1 / 60)
                target.bind()
                game.scene.draw()
                view.render()
                if step in (20, 39):
                    shots.append(target.read().astype(int))
                if shared and step == 20:
                    storage = view.storages[0]
                    rows = [r for c, r in view.characters if np.shares_memory(c.vertices, storage.array)]
                    assert len(rows) == len(game.characters) and all(r.shared is not None for r in rows)
            pictures[shared] = shots
            view.release()
        for a, b in zip(pictures[True], pictures[False], strict=True):
            assert (a != b).any(axis=2).sum() == 0
            assert (a.std(axis=(0, 1)) > 5).all()  # (a picture with something in it)
    finally:
        window.close()


def test_a_look_target_and_legs_set_mid_run_are_honoured_by_the_systems():
    """The look and foot systems list their members when the scene's structure changes; a target or the legs a
    script sets later are still what each component does (the batch against the reference, the look turned, the
    player's feet no longer placed)."""
    from engine.animation.foot_ik import FootIK
    from engine.animation.look_at import LookAt
    text = scene_text(4, 6, [("ramp", 0.0, 60.0, 100.0)], 600.0)  # (the player walks up it from the start)
    a, b = twin_scenes(text, "hold W 2.0")
    chosen, placed = None, [0, 0]
    for step in range(90):
        foot = a.player.get_component(FootIK)
        placed[step > 30] += foot.hips_drop > 0 or any(t > 0 for t in foot.tilt)
        if step == 30:  # (one not looking, far from the player: the system would have left it alone)
            far = [k for k, n in enumerate(a.npcs) if n.get_component(LookAt).weight == 0.0]
            chosen = max(far, key=lambda k: np.linalg.norm(a.npcs[k].world_position - a.player.world_position))
        for game in (a, b):
            if step == 30:
                point = game.npcs[chosen].world_position + [0.0, 150.0, 300.0]
                game.npcs[chosen].get_component(LookAt).target = lambda point=point: point
                game.player.get_component(FootIK).legs = []  # (its feet left as the clip has them from now on)
            game.scene.update(1 / 60)
        assert_same(a, b, step)
    assert a.npcs[chosen].get_component(LookAt).weight > 0.5
    assert placed[0] > 0 and placed[1] == 0  # (the player's feet were placed on the ramp before, and not after)
