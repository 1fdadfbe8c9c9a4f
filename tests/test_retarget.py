"""Retargeting: joint mapping, the transfer relative to bind poses, hips scaled by leg length, feet kept
by two-bone IK, the command, and clips for another rig in pose and the viewer. Rigs are made at test time from the
sample (renamed, reoriented, rescaled) and taken from the shared files."""

from __future__ import annotations

import numpy as np
import pytest

from engine.animation.clip import AnimationClip, Skeleton, world_from_local
from engine.animation.ik import rotate, two_bone_rotations
from engine.animation.retarget import leg_chains, match_joints, normalised, retarget
from engine.cli import main
from engine.maths import euler_to_quat, quat_to_matrix
from tests.conftest import ASSETS, LAB, SHARED

WALK = ASSETS / "guy_walk.htr"


def sample():
    return AnimationClip.load(WALK)


def worlds(clip: AnimationClip, skeleton: Skeleton) -> np.ndarray:
    return world_from_local(clip.reordered(skeleton.names).frame_matrices(), skeleton.parents)


def reoriented(skeleton: Skeleton, prefix: str = "mixamorig:", seed: int = 3) -> Skeleton:
    """The same rig (joint positions) renamed, every joint's bind frame turned by a random rotation."""
    turn = quat_to_matrix(euler_to_quat(np.random.default_rng(seed).uniform(-90, 90, (len(skeleton), 3)), "ZYX"))
    local = skeleton.bind_local.copy()
    for j, p in enumerate(skeleton.parents):
        above = turn[p].T if p >= 0 else np.eye(3)
        local[j, :3, :3] = above @ skeleton.bind_local[j, :3, :3] @ turn[j]
        local[j, :3, 3] = above @ skeleton.bind_local[j, :3, 3]
    names = [prefix + n.replace("Toe_End", "ToeEnd") for n in skeleton.names]
    return Skeleton(names, skeleton.parents.copy(), local)


def height(skeleton: Skeleton) -> float:
    return float(np.ptp(skeleton.bind_world[:, :3, 3], axis=0).max())


# -- mapping ------------------------------------------------------------------------------------------------------------
def test_joints_match_exactly_then_by_normalised_name_then_by_a_map():
    assert normalised("mixamorig:Left_Toe-End") == normalised("LeftToeEnd") == "lefttoeend"
    target = ["Hips", "LeftToe_End", "Spine", "Tail", "Jaw"]
    source = ["Character1_Hips", "Character1_LeftToeEnd", "Character1_Spine", "Character1_Eye", "Character1_Chin"]
    joints = match_joints(target, source, {"Jaw": "Character1_Chin"})
    assert [source[s] if s >= 0 else None for s in joints.source] == \
        ["Character1_Hips", "Character1_LeftToeEnd", "Character1_Spine", None, "Character1_Chin"]
    assert joints.how == ["name", "name", "name", "", "map"] and joints.unmatched_sources == ["Character1_Eye"]
    assert joints.line() == ("retargeted: 4 of 5 joints matched (3 name, 1 map); the other 1 keep their bind pose; "
                             "1 source joints unused")
    assert "  Tail: no source, bind pose" in joints.lines()
    namespaced = match_joints(["Hips", "Spine"], ["bombot2_test:Hips", "bombot2_test:Spine"])
    assert namespaced.matched == 2


def test_a_rig_renamed_and_reoriented_gets_the_same_world_joint_positions():
    skeleton, walk = sample()
    target = reoriented(skeleton)
    out, joints = retarget(walk, skeleton, target, keep_feet=False)  # the transfer alone, exactly
    assert joints.matched == len(target)
    error = np.abs(worlds(out, target)[..., :3, 3] - worlds(walk, skeleton)[..., :3, 3]).max()
    assert error <= 1e-6 * height(skeleton), error


UNREAL = {"Hips": "pelvis", "Spine": "spine_01", "Spine1": "spine_02", "Spine2": "spine_03", "Neck": "neck_01",
          "Head": "head", "HeadTop_End": "head_end", "Shoulder": "clavicle", "Arm": "upperarm", "ForeArm": "lowerarm",
          "Hand": "hand", "HandEnd": "hand_end", "UpLeg": "thigh", "Leg": "calf", "Foot": "foot", "ToeBase": "ball",
          "Toe_End": "ball_end"}
BIPED = {"Hips": "Pelvis", "Spine": "Spine", "Spine1": "Spine1", "Spine2": "Spine2", "Neck": "Neck", "Head": "Head",
         "HeadTop_End": "HeadNub", "Shoulder": "Clavicle", "Arm": "UpperArm", "ForeArm": "Forearm", "Hand": "Hand",
         "HandEnd": "HandNub", "UpLeg": "Thigh", "Leg": "Calf", "Foot": "Foot", "ToeBase": "Toe0", "Toe_End": "Toe0Nub"}


def renamed(skeleton: Skeleton, convention: str) -> Skeleton:
    """The rig (reoriented) with its joints named as Unreal's mannequin or 3ds Max's Biped name them."""
    turned = reoriented(skeleton, prefix="")
    names = []
    for name in skeleton.names:
        side = "l" if name.startswith("Left") else "r" if name.startswith("Right") else ""
        part = UNREAL[name.removeprefix("Left").removeprefix("Right")] if convention == "unreal" else \
            BIPED[name.removeprefix("Left").removeprefix("Right")]
        if convention == "unreal":
            names.append(f"{part}_{side}" if side else part)
        else:
            names.append(f"Bip01 {side.upper()} {part}" if side else f"Bip01 {part}")
    return Skeleton(names, turned.parents, turned.bind_local)


def test_humanoid_joints_are_one_name_across_conventions():
    from engine.animation.humanoid_names import humanoid_index, humanoid_name
    same = {"LeftUpLeg": ["thigh_l", "Bip01 L Thigh", "DEF-thigh.L", "UpperLeg.L", "LeftUpperLeg", "L_Thigh",
                          "mixamorig:LeftUpLeg", "Character1_LeftUpLeg"],
            "RightForeArm": ["lowerarm_r", "Bip001 R Forearm", "DEF-forearm.R", "LowerArm.R", "RightForeArm"],
            "Spine": ["spine_01", "Bip01 Spine", "Spine"], "Spine1": ["spine_02", "Bip01 Spine1", "Spine1", "Chest"],
            "Hips": ["pelvis", "Bip01 Pelvis", "Hips"], "LeftToeBase": ["ball_l", "Bip01 L Toe0", "DEF-toe.L", "LeftToes"],
            "Spine2": ["spine_03", "Bip01 Spine2", "UpperChest"], "Neck": ["neck_01", "Bip01 Neck", "Neck"],
            "LeftHandIndex2": ["index_02_l", "LeftHandIndex2"], "RightShoulder": ["clavicle_r", "Bip01 R Clavicle"]}
    for part, names in same.items():
        assert [humanoid_name(n) for n in names] == [part] * len(names), part
    for name in ["upperarm_twist_01_l", "ik_foot_l", "ik_hand_root", "root", "Bip01", "Bip01 HeadNub", "DEF-spine",
                 "DEF-thigh.L.001", "ORG-thigh.L", "LeftToe_End", "HeadTop_End", "leg_joint_L_1", "LeftFootIK",
                 "LeftKneeCtrl", "LeftHeelRoll"]:
        assert humanoid_name(name) is None, name  # (twist bones, IK targets, end sites, a root: no humanoid part)
    assert humanoid_index(["thigh_l", "LeftUpLeg", "calf_l"]) == {"LeftLeg": 2}  # (two joints say one part: neither)


@pytest.mark.parametrize("convention", ["unreal", "biped"])
def test_a_clip_plays_on_a_rig_named_as_unreal_or_biped_name_it_with_no_joint_map(convention):
    """Mixamo's names on one side, Unreal's mannequin's (or 3ds Max Biped's) on the other: every humanoid joint is
    matched by its part, both ways, and the poses are the same (before this, nothing matched but a few by name)."""
    skeleton, walk = sample()
    target = renamed(skeleton, convention)
    out, joints = retarget(walk, skeleton, target, keep_feet=False)
    ends = [j for j, n in enumerate(skeleton.names) if n.endswith(("_End", "End"))]
    assert joints.matched == len(target) - len(ends) and set(joints.how) <= {"humanoid", "name", ""}
    assert [target.names[j] for j in range(len(target)) if joints.source[j] < 0] == [target.names[j] for j in ends]
    error = np.abs(worlds(out, target)[..., :3, 3] - worlds(walk, skeleton)[..., :3, 3]).max()
    assert error <= 1e-6 * height(skeleton), error
    back, joints = retarget(out, target, skeleton, keep_feet=False)  # (and the other way)
    assert joints.matched == len(skeleton) - len(ends)
    error = np.abs(worlds(back, skeleton)[..., :3, 3] - worlds(walk, skeleton)[..., :3, 3]).max()
    assert error <= 1e-6 * height(skeleton), error
    assert len(leg_chains(target)) == 2  # (the legs are found by their parts' names too)


def test_a_rig_whose_names_say_nothing_has_its_humanoid_parts_found_from_its_shape():
    """Joints called ``j0`` … ``j26`` (and the lab's 41-joint rig, so renamed): the legs from the bind pose, the hips
    where they meet, the spine to the highest joint, the arms where two chains leave it sideways, out to the hands.
    The same parts as the names give, and a clip retargets onto the rig with no map, as onto the named one."""
    from engine.animation.humanoid_names import humanoid_index
    from engine.animation.humanoid_structure import structural_parts
    skeleton, walk = sample()
    rigs = [skeleton]
    if (LAB / "jab.HTR").exists():
        from engine.formats import read_htr
        rigs.append(Skeleton.from_htr(read_htr(LAB / "jab.HTR")))
    for rig in rigs:
        by_name, by_shape = humanoid_index(rig.names), structural_parts(reoriented(rig, prefix=""))
        assert len(by_shape) == 22 and all(by_name[part] == j for part, j in by_shape.items())
    nameless = reoriented(skeleton, prefix="")
    nameless = Skeleton([f"j{k}" for k in range(len(skeleton))], nameless.parents, nameless.bind_local)
    out, joints = retarget(walk, skeleton, nameless, keep_feet=False)
    assert joints.matched == 22 and joints.how.count("structure") == 22 and "22 structure" in joints.line()
    error = np.abs(worlds(out, nameless)[..., :3, 3] - worlds(walk, skeleton)[..., :3, 3]).max()
    assert error <= 1e-6 * height(skeleton), error
    back, joints = retarget(out, nameless, skeleton, keep_feet=False)  # (and from it)
    assert joints.matched == 22
    assert np.abs(worlds(back, skeleton)[..., :3, 3] - worlds(walk, skeleton)[..., :3, 3]).max() <= 1e-6 * height(skeleton)
    assert structural_parts(Skeleton(["a", "b"], np.array([-1, 0]), skeleton.bind_local[:2])) == {}  # (no legs: none)
    if len(rigs) > 1:  # the lab's jab with ground contact: the same poses on the nameless rig as on the named one
        jab = AnimationClip.from_htr(read_htr(LAB / "jab.HTR"))
        named = Skeleton(skeleton.names, nameless.parents, nameless.bind_local)
        on_named, on_nameless = retarget(jab, rigs[1], named)[0], retarget(jab, rigs[1], nameless)[0]
        assert np.abs(worlds(on_named, named)[..., :3, 3] - worlds(on_nameless, nameless)[..., :3, 3]).max() < 1e-6


def test_bones_half_as_long_again_scale_the_root_path_and_keep_the_rotations():
    skeleton, walk = sample()
    local = skeleton.bind_local.copy()
    local[:, :3, 3] *= 1.5
    big = Skeleton(skeleton.names, skeleton.parents.copy(), local)
    walk = walk.reordered(skeleton.names)
    walk.translations[:, 0] += np.linspace([0, 0, 0], [0, 0, 60], walk.num_frames)  # the hips travel 60 cm
    walk.__dict__.pop("packed_tracks", None)
    out, _ = retarget(walk, skeleton, big, keep_feet=False)
    a, b = worlds(walk, skeleton), worlds(out, big)
    np.testing.assert_allclose(b[:, 0, :3, 3], 1.5 * a[:, 0, :3, 3], atol=1e-9)
    np.testing.assert_allclose(b[..., :3, :3], a[..., :3, :3], atol=1e-9)


def other_proportions():
    """The sample's skeleton with shorter thighs and longer shins, the hips raised so the feet stay on the ground."""
    skeleton, walk = sample()
    local = skeleton.bind_local.copy()
    for side in ("Left", "Right"):
        local[skeleton.index(f"{side}Leg"), :3, 3] *= 0.8
        local[skeleton.index(f"{side}Foot"), :3, 3] *= 1.3
    shifted = Skeleton(skeleton.names, skeleton.parents.copy(), local)
    ankle = skeleton.index("LeftFoot")
    local[0, 1, 3] += skeleton.bind_world[ankle, 1, 3] - shifted.bind_world[ankle, 1, 3]
    return skeleton, walk, Skeleton(skeleton.names, skeleton.parents.copy(), local)


def test_keep_feet_puts_the_contact_foot_on_the_ground_on_another_build():
    skeleton, walk, target = other_proportions()
    source = worlds(walk, skeleton)
    joints = match_joints(target.names, skeleton.names)
    for keep, bound in ((False, None), (True, 1.0)):
        out, _ = retarget(walk, skeleton, target, keep_feet=keep)
        w = worlds(out, target)
        for hip, knee, _ in leg_chains(target):
            lengths = np.linalg.norm(w[:, knee, :3, 3] - w[:, hip, :3, 3], axis=1)
            assert np.ptp(lengths) < 1e-6  # bone lengths stay the target's
        worst = contact_feet_error(out, target, source, joints)
        if bound is None:
            assert worst > 2.0  # without contact the longer shins sink or float the stance foot
        else:
            assert worst <= bound, worst


def test_a_source_with_a_zero_base_pose_takes_its_hip_height_from_its_frames(tmp_path):
    from tests.test_wild import zero_base_htr
    skeleton, walk = sample()
    zero_skeleton, zero_walk = AnimationClip.load(zero_base_htr(tmp_path / "zero.htr"))
    out, joints = retarget(zero_walk, zero_skeleton, skeleton, keep_feet=False)
    assert joints.matched == len(skeleton)
    hips = worlds(out, skeleton)[:, 0, 1, 3]
    assert np.abs(hips - worlds(walk, skeleton)[:, 0, 1, 3]).max() < 0.5  # the walk's own hips, from its frames
    np.testing.assert_allclose(worlds(out, skeleton)[..., :3, :3], worlds(walk, skeleton)[..., :3, :3], atol=1e-9)


# -- the two-bone solver -----------------------------------------------------------------------------------------------
def test_two_bone_ik_reaches_what_it_can_keeps_lengths_and_bends_to_the_pole():
    rng = np.random.default_rng(0)
    root = rng.normal(size=(500, 3))
    middle = root + rng.normal(size=(500, 3)) * 30
    tip = middle + rng.normal(size=(500, 3)) * 30
    upper, lower = np.linalg.norm(middle - root, axis=1), np.linalg.norm(tip - middle, axis=1)
    target = root + rng.normal(size=(500, 3)) * (upper + lower)[:, None] * 0.6
    pole = root + rng.normal(size=(500, 3)) * 30
    q_root, q_middle = two_bone_rotations(root, middle, tip, target, pole)
    new_middle = root + rotate(q_root, middle - root)
    new_tip = new_middle + rotate(q_middle, rotate(q_root, tip - middle))
    distance = np.linalg.norm(target - root, axis=1)
    reachable = (distance <= upper + lower) & (distance >= np.abs(upper - lower))
    assert np.linalg.norm(new_tip - target, axis=1)[reachable].max() < 1e-3  # well within 0.1 cm
    assert np.abs(np.linalg.norm(new_middle - root, axis=1) - upper).max() < 1e-6
    assert np.abs(np.linalg.norm(new_tip - new_middle, axis=1) - lower).max() < 1e-6
    far = distance > upper + lower  # out of reach: straight at it, lengths kept
    aim = (target - root)[far] / distance[far, None]
    np.testing.assert_allclose((new_tip - root)[far] / (upper + lower)[far, None], aim, atol=1e-6)
    normal = np.cross(target - root, pole - root)
    assert (np.sum(np.cross(target - root, new_middle - root) * normal, axis=1)[reachable] > -1e-6).all()


# -- the command and the tools --------------------------------------------------------------------------------------------
def test_retarget_writes_an_htr_that_plays_the_same_poses(tmp_path, capsys):
    skeleton, walk = sample()
    from engine.animation.htr_export import clip_to_htr
    from engine.formats.htr import write_htr
    target = reoriented(skeleton)
    write_htr(clip_to_htr(target, AnimationClip("rest", 30.0, target.bind_local[None, :, :3, 3].copy(),
                                                 np.array([euler_to_quat(np.zeros(3), "ZYX")] * len(target))[None],
                                                 np.ones((1, len(target))), target.names)), tmp_path / "rig.htr")
    (tmp_path / "map.toml").write_text('"mixamorig:LeftToeEnd" = "LeftToe_End"\n')
    assert main(["retarget", str(WALK), "--to", str(tmp_path / "rig.htr"), "--out", str(tmp_path / "walk.htr"),
                 "--map", str(tmp_path / "map.toml"), "--verbose", "--no-keep-feet"]) == 0
    out = capsys.readouterr().out
    assert "retargeted: 27 of 27 joints matched (" in out and "1 map" in out
    assert "  mixamorig:Hips ← Hips (name)" in out
    rig, played = AnimationClip.load(tmp_path / "walk.htr")
    error = np.abs(worlds(played, rig)[..., :3, 3] - worlds(walk, skeleton)[..., :3, 3]).max()
    assert error <= 1e-4 * height(skeleton), error


def test_a_map_file_that_is_not_a_map_is_one_line(tmp_path, capsys):
    (tmp_path / "map.toml").write_text("Hips = 3\n")
    assert main(["retarget", str(WALK), "--to", str(WALK), "--out", str(tmp_path / "x.htr"), "--map",
                 str(tmp_path / "map.toml")]) == 1
    assert capsys.readouterr().err.strip() == (f"error: {tmp_path / 'map.toml'}:key 'Hips': a joint map line is "
                                               "target = \"source joint\", got 3")


def test_pose_and_the_viewer_retarget_a_clip_for_another_rig_and_say_so(tmp_path, capsys):
    skeleton, walk = sample()
    from engine.animation.htr_export import clip_to_htr
    from engine.formats.htr import write_htr
    write_htr(clip_to_htr(reoriented(skeleton, "Character1_"), retarget(walk, skeleton, reoriented(skeleton,
              "Character1_"))[0]), tmp_path / "foreign.htr")
    files = ["--obj", str(ASSETS / "guy.obj"), "--weights", str(ASSETS / "guy_weights.xml")]
    with pytest.warns(UserWarning, match=r"foreign.htr: a clip for another rig \(27 joints\): retargeted: 27 of 27 "
                      "joints matched"):
        assert main(["pose", *files, "--htr", str(tmp_path / "foreign.htr"), "--bind-pose",
                     str(ASSETS / "guy_idle.htr"), "--frame", "9", "--out", str(tmp_path / "p.obj")]) == 0
    from engine.formats.obj import read_obj
    from engine.skinning import SkinnedGameObject
    expected = SkinnedGameObject.load(ASSETS / "guy.obj", ASSETS / "guy_weights.xml", WALK).pose_mesh(frame=9)
    assert np.abs(read_obj(tmp_path / "p.obj").positions - expected.positions).max() < 1e-3


def edge_stretch(character, clip: int) -> float:
    """The largest ratio of a mesh edge's length to its bind length over every frame of a clip."""
    mesh = character.bind_mesh
    tri = mesh.corner_v[mesh.triangles]
    edges = np.unique(np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1), axis=0)
    bind = np.linalg.norm(mesh.positions[edges[:, 0]] - mesh.positions[edges[:, 1]], axis=1)
    keep = bind > 1e-6
    character.animator.set_clip(clip)
    worst = 0.0
    for frame in range(character.animator.current.num_frames):
        p = character.pose_mesh(frame=frame).positions
        worst = max(worst, float((np.linalg.norm(p[edges[keep, 0]] - p[edges[keep, 1]], axis=1) / bind[keep]).max()))
    return worst


@pytest.mark.parametrize("source", ["lab jab (a Mixamo rig, 41 joints)", "Kenney (Maya FBX, 45 joints)"])
def test_the_viewer_plays_a_clip_from_another_rig_stretching_the_skin_no_more_than_its_own_clips(tmp_path, source):
    import warnings

    from engine.skinning import SkinnedGameObject
    from game.app import main as game
    if source.startswith("lab"):
        if not (LAB / "jab.HTR").exists():
            pytest.skip("no lab files")
        clip = LAB / "jab.HTR"
    else:
        kenney = SHARED / "fbx" / "maya_kenney_character_7700_binary.fbx"
        if not kenney.exists():
            pytest.skip("no FBX files")
        clip = tmp_path / "kenney.htr"
        assert main(["retarget", str(kenney), "--to", str(WALK), "--out", str(clip), "--keep-feet"]) == 0
    files = ["--obj", str(ASSETS / "guy.obj"), "--weights", str(ASSETS / "guy_weights.xml"), "--htr", str(WALK),
             "--htr", str(clip)]
    assert game(["view", "--headless", *files, "--clip", "1", "--frames", "20", "--size", "96x96", "--screenshot",
                 str(tmp_path / "shot.png")]) == 0
    own = sorted(ASSETS.glob("guy_*.htr"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        guy = SkinnedGameObject.load(ASSETS / "guy.obj", ASSETS / "guy_weights.xml", [*own, clip])
    # the target's own bone lengths: the skin stretches no further than the sample's own clips stretch it
    assert edge_stretch(guy, len(own)) <= max(edge_stretch(guy, k) for k in range(len(own)))


def contact_feet_error(out: AnimationClip, target: Skeleton, source_world: np.ndarray, joints) -> float:
    """The largest distance of a target foot's lowest joint from its bind clearance, where the source's is down."""
    from engine.animation.clip import descendants
    world = worlds(out, target)
    worst = 0.0
    for _, _, ankle in leg_chains(target):
        height = source_world[:, joints.source[ankle], 1, 3]
        contact = height <= height.min() + 2.0
        foot = descendants(target.parents, ankle)
        lowest = world[contact][:, foot, 1, 3].min(axis=1)
        worst = max(worst, float(np.abs(lowest - target.bind_world[foot, 1, 3].min()).max()))
    return worst


@pytest.mark.parametrize("source, target", [("sample", "lab"), ("lab", "sample"), ("run", "lab")])
def test_retargeted_feet_touch_the_targets_ground_where_the_sources_do(source, target):
    if not (LAB / "jab.HTR").exists():
        pytest.skip("no lab files")
    files = {"sample": ASSETS / "guy_walk.htr", "run": ASSETS / "guy_run.htr", "lab": LAB / "jab.HTR"}
    s_skeleton, s_clip = AnimationClip.load(files[source])
    t_skeleton, _ = AnimationClip.load(files[target])
    out, joints = retarget(s_clip, s_skeleton, t_skeleton)
    assert contact_feet_error(out, t_skeleton, worlds(s_clip, s_skeleton), joints) < 3.0
    without, _ = retarget(s_clip, s_skeleton, t_skeleton, keep_feet=False)
    assert contact_feet_error(without, t_skeleton, worlds(s_clip, s_skeleton), joints) > 3.0  # what contact mends


def test_an_in_place_cycle_keeps_its_stride_with_its_feet_on_the_ground():
    from engine.animation.stride import stride_speed
    skeleton, walk = sample()
    out, _ = retarget(walk, skeleton, skeleton)
    assert stride_speed(out, skeleton).speed == pytest.approx(stride_speed(walk, skeleton).speed, rel=0.03)


def test_a_z_up_source_in_metres_lands_upright_on_a_y_up_rig_in_centimetres():
    """The sample's rig and walk under a root turned Z up and scaled to metres (as an exporter's armature does)."""
    skeleton, walk = sample()
    change = np.eye(4)
    change[:3, :3] = 0.01 * quat_to_matrix(euler_to_quat(np.array([90.0, 0.0, 0.0]), "XYZ"))
    local = skeleton.bind_local.copy()
    local[0] = change @ local[0]
    z_up = Skeleton(skeleton.names, skeleton.parents.copy(), local)
    walk = walk.reordered(skeleton.names)
    frames = walk.frame_matrices().copy()
    frames[:, 0] = change @ frames[:, 0]
    from engine.maths import polar
    translations, rotations, stretch = polar(frames)
    scales = np.ones(frames.shape[:2])
    scales[:, 0] = 0.01
    clip = AnimationClip("z_up", walk.fps, translations, rotations, scales, list(skeleton.names))
    assert abs(worlds(clip, z_up)[0, 0, 2, 3] - 0.01 * worlds(walk, skeleton)[0, 0, 1, 3]) < 1e-9  # its hips: z up, m
    out, _ = retarget(clip, z_up, skeleton, keep_feet=False)
    error = np.abs(worlds(out, skeleton)[..., :3, 3] - worlds(walk, skeleton)[..., :3, 3]).max()
    assert error <= 1e-6 * height(skeleton), error


def test_a_result_whose_hips_fly_off_is_a_warning_naming_the_joint_and_the_frame():
    skeleton, walk = sample()
    walk = walk.reordered(skeleton.names)
    walk.translations[:, 0, 1] += np.linspace(0, 40_000, walk.num_frames)  # 400 m up by its last frame
    walk.__dict__.pop("packed_tracks", None)
    with pytest.warns(UserWarning, match=r"the hips \(Hips\) leave the target's height by \d+ cm at frame \d+"):
        retarget(walk, skeleton, skeleton, keep_feet=False)


def standing_hips(skeleton: Skeleton, world: np.ndarray, pelvis: int) -> float:
    """How high the rig's hips stand above its ground with its legs straight: the hips above each thigh's joint, the
    thigh and the shin end to end, the ankle above the ground (a rig bound in a crouch stands taller than it is
    bound)."""
    p, ground = world[:, :3, 3], world[:, 1, 3].min()
    return float(np.mean([p[pelvis, 1] - p[h, 1] + np.linalg.norm(p[k] - p[h]) + np.linalg.norm(p[a] - p[k]) +
                          p[a, 1] - ground for h, k, a in leg_chains(skeleton)]))


@pytest.mark.parametrize("source, target", [("sample", "lab"), ("lab", "sample"), ("run", "lab"), ("kenney", "lab"),
                                            ("kenney", "sample")])
def test_retargeted_hips_rise_and_fall_as_the_sources_scaled_by_standing_height(source, target):
    """The lab's rig is bound in a crouch (hips 82 cm up, 101 cm standing), the sample standing: the turns are carried
    from each rig standing straight, so a walk does not crouch the lab's rig, nor the jab stand the sample up."""
    from engine.animation.retarget import _hip, up_rotation
    from engine.convert.rig_files import load_rig
    files = {"sample": ASSETS / "guy_walk.htr", "run": ASSETS / "guy_run.htr", "lab": LAB / "jab.HTR",
             "kenney": SHARED / "fbx" / "maya_kenney_character_7700_binary.fbx"}
    if not files[source].exists() or not files[target].exists():
        pytest.skip("no lab or FBX files")
    s_skeleton, clips = load_rig(files[source], 30.0)
    t_skeleton, _ = load_rig(files[target], 30.0)
    out, joints = retarget(clips[0], s_skeleton, t_skeleton)
    hip = _hip(t_skeleton, joints)
    s_hip = int(joints.source[hip])
    up = up_rotation(s_skeleton, s_hip)
    s_world, s_bind = up @ worlds(clips[0], s_skeleton), up @ s_skeleton.bind_world
    s_height = s_world[:, s_hip, 1, 3] - s_bind[:, 1, 3].min()
    t_height = worlds(out, t_skeleton)[:, hip, 1, 3] - t_skeleton.bind_world[:, 1, 3].min()
    t_standing = standing_hips(t_skeleton, t_skeleton.bind_world, hip)
    expected = t_standing * s_height / standing_hips(s_skeleton, s_bind, s_hip)
    assert np.abs(t_height - expected).max() < 0.15 * t_standing


def test_a_boxers_guard_on_a_t_posed_rig_holds_the_fists_up():
    """The lab's rig is bound in its guard (fists by the chin), the sample in a T-pose: carried from each rig's arms
    held out level, the jab on the sample raises its hands above its elbows as the lab's are (from a T-pose bind's
    turns alone the arms stay out level)."""
    from engine.animation.retarget import arm_chains
    if not (LAB / "jab.HTR").exists():
        pytest.skip("no lab files")
    s_skeleton, jab = AnimationClip.load(LAB / "jab.HTR")
    skeleton, _ = sample()
    out, _ = retarget(jab, s_skeleton, skeleton)
    world, s_world = worlds(out, skeleton), worlds(jab, s_skeleton)
    arms, s_arms = arm_chains(skeleton), arm_chains(s_skeleton)
    assert len(arms) == len(s_arms) == 2
    for (_, elbow, hand), (_, s_elbow, s_hand) in zip(arms, s_arms, strict=True):
        raised = np.median(world[:, hand, 1, 3] - world[:, elbow, 1, 3])
        s_raised = np.median(s_world[:, s_hand, 1, 3] - s_world[:, s_elbow, 1, 3])
        assert s_raised > 15.0 and raised > 0.6 * s_raised, (raised, s_raised)


@pytest.mark.parametrize("source, target", [("lab jab", "sample"), ("Kenney", "sample"), ("lab jab", "Kenney")])
def test_the_retargeted_skin_stands_on_the_targets_ground(tmp_path, source, target):
    """A character's skin, posed over a clip of another rig (retargeted as it loads): its lowest vertex within 3 cm of
    the floor wherever a source foot is down (no floating), and never 3 cm under it, a foot in the air included (the
    lab's boxer rises on his toes: his heel up, the sample's toes went 8 cm under the floor, Kenney's 11 cm)."""
    import warnings

    from engine.animation.retarget import _contacts
    from engine.convert.rig_files import load_rig
    from engine.skinning import SkinnedGameObject
    kenney = SHARED / "fbx" / "maya_kenney_character_7700_binary.fbx"
    clips = {"lab jab": LAB / "jab.HTR", "Kenney": tmp_path / "kenney.htr"}
    if not (LAB / "jab.HTR").exists() or not kenney.exists():
        pytest.skip("no lab or FBX files")
    if target == "Kenney":
        assert main(["convert", str(kenney), "--out", str(tmp_path / "k")]) == 0
        files = [tmp_path / "k" / f"{kenney.stem}{suffix}" for suffix in (".obj", "_weights.xml", "_Take_001.htr")]
    else:
        files = [ASSETS / "guy.obj", ASSETS / "guy_weights.xml", WALK]
        assert main(["retarget", str(kenney), "--to", str(WALK), "--out", str(clips["Kenney"])]) == 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        character = SkinnedGameObject.load(files[0], files[1], [files[2], clips[source]])
    s_skeleton, s_clips = load_rig(clips[source], 30.0)
    t_skeleton = AnimationClip.load(files[2])[0]
    _, joints = retarget(s_clips[0], s_skeleton, t_skeleton)
    down = np.any([contact for _, contact in _contacts(t_skeleton, worlds(s_clips[0], s_skeleton), joints)], axis=0)
    character.animator.set_clip(1)
    frames = character.animator.current.num_frames
    lowest = np.array([character.pose_mesh(frame=f).positions[:, 1].min() for f in range(frames)])
    above = lowest - character.bind_mesh.positions[:, 1].min()
    assert (above > -3.0).all(), above.min()
    assert (np.abs(above)[down[:frames]] < 3.0).all(), np.abs(above)[down[:frames]].max()
