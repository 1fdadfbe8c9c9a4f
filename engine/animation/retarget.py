"""Retargeting: a clip made for one rig, played on another (other names, extra joints, bone lengths, bind
orientations), as three.js's ``SkeletonUtils.retargetClip`` and Unity's Humanoid avatars do.

- **Joint mapping** (:func:`match_joints`): by name exactly, then by a normalised name (case, ``_ - .`` and
  spaces ignored, namespace prefixes such as ``mixamorig:``, ``Character1_`` or ``bombot2_test:`` dropped),
  then from a map (target = source). Target joints with no source keep their bind pose; source joints with
  no target are ignored.
- **Transfer** (:func:`retarget`): each matched joint's world rotation is carried relative to the two rigs'
  standing poses, ``R_t(t) = R_s(t) · R_s(stand)^-1 · R_t(stand)``, so rigs whose joints are oriented differently
  still move the same way in the world. A rig's standing pose (:func:`standing_pose`) is its bind pose with the legs
  straight and down and the arms straight and level: a rig bound in a crouch or a guard and one bound in a T-pose
  then stand, crouch and raise their fists alike. The hips' path is scaled by the ratio of the two rigs' leg
  lengths; every other joint keeps the target's bone lengths.
- **Feet** (``keep_feet``): while a source foot is in contact, the target's ankle is held where the contact
  began, at its bind height above the ground, by :mod:`engine.animation.ik`; a foot in the air that would go under
  the ground (a boxer on his toes, his heel up) is lifted onto it where it is. Given the target's skin on its feet
  (``soles``), its lowest point is what stands on the ground, not its lowest joint.

A source needs only its rest orientations and its frames: an HTR whose base pose has every translation 0
(offsets in the frames) is a fine source; its hip height is then taken from its first frame.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np

from engine.animation.clip import AnimationClip, Skeleton, descendants, joint_depths, world_from_local
from engine.animation.humanoid_structure import humanoid_parts
from engine.animation.ik import chain_locals, rotation_between, two_bone_rotations
from engine.errors import EngineError, listed
from engine.maths import compose, invert_affine, polar, quat_multiply, quat_to_matrix

CONTACT_HEIGHT = 2.0  # cm above its lowest: a source ankle this low is in contact (the game's foot-skate rule)


def normalised(name: str) -> str:
    """``mixamorig:Left_Toe-End`` → ``lefttoeend``: the namespace dropped, case and ``_ - .`` and spaces ignored."""
    return re.sub(r"[\s_.\-]+", "", name.rsplit(":", 1)[-1]).lower()


def _without_common_prefix(names: list[str]) -> list[str]:
    """Names with a prefix that every one of them shares, up to a ``_`` or ``:`` (``Character1_``), dropped."""
    if len(names) < 2:
        return names
    prefix = names[0]
    for n in names[1:]:
        while not n.startswith(prefix):
            prefix = prefix[:-1]
    cut = max(prefix.rfind("_"), prefix.rfind(":")) + 1
    return [n[cut:] or n for n in names] if cut > 0 else names


@dataclass
class JointMap:
    """``source[j]``: the source joint index of target joint ``j`` (-1: none); ``how[j]``: exact, name or map."""

    source: np.ndarray
    how: list[str]
    target_names: list[str]
    source_names: list[str]
    unmatched_sources: list[str] = field(default_factory=list)

    @property
    def matched(self) -> int:
        return int((self.source >= 0).sum())

    def line(self) -> str:
        """One line: how many target joints were matched."""
        ways = {k: self.how.count(k) for k in ("exact", "name", "humanoid", "structure", "map") if self.how.count(k)}
        detail = ", ".join(f"{v} {k}" for k, v in ways.items())
        return (f"retargeted: {self.matched} of {len(self.target_names)} joints matched ({detail}); the other "
                f"{len(self.target_names) - self.matched} keep their bind pose; {len(self.unmatched_sources)} source "
                "joints unused")

    def lines(self) -> list[str]:
        """Every target joint and where its motion comes from (``--verbose``)."""
        out = [f"  {t} ← {self.source_names[s]} ({how})" if s >= 0 else f"  {t}: no source, bind pose"
               for t, s, how in zip(self.target_names, self.source, self.how, strict=True)]
        return out + [f"  (unused source joint {n})" for n in self.unmatched_sources]


def match_joints(target: list[str], source: list[str], mapping: dict[str, str] | None = None,
                 target_rig: Skeleton | None = None, source_rig: Skeleton | None = None) -> JointMap:
    """Target joint → source joint, by exact name, then normalised name, then humanoid part across naming
    conventions (:func:`~engine.animation.humanoid_names.humanoid_name`: Unreal's ``thigh_l``, Biped's
    ``Bip01 L Thigh`` and Mixamo's ``LeftUpLeg`` are one; with the rigs given, a rig whose names say little has its
    parts found from its shape: ``structure``), then ``mapping`` (target = source)."""
    index = {n: k for k, n in enumerate(source)}
    stripped_source = _without_common_prefix(source)
    stripped_target = _without_common_prefix(target)
    by_norm: dict[str, int] = {}
    for k, n in enumerate(stripped_source):
        by_norm.setdefault(normalised(n), k)
    out, how = np.full(len(target), -1, np.int64), [""] * len(target)
    for j, name in enumerate(target):
        if name in index:
            out[j], how[j] = index[name], "exact"
        elif normalised(stripped_target[j]) in by_norm:
            out[j], how[j] = by_norm[normalised(stripped_target[j])], "name"
    (by_part, shaped), taken = humanoid_parts(source, source_rig), set(out[out >= 0].tolist())
    target_parts, target_shaped = humanoid_parts(target, target_rig)
    for part, j in target_parts.items():  # (a part only one joint of each rig has)
        s = by_part.get(part)
        if out[j] < 0 and s is not None and s not in taken:
            out[j], how[j] = s, "structure" if part in shaped or part in target_shaped else "humanoid"
            taken.add(s)
    for t, s in (mapping or {}).items():
        if t not in target:
            raise EngineError(f"the map names target joint {t!r}, which the target rig does not have")
        if s not in index:
            raise EngineError(f"the map names source joint {s!r} for {t!r}, which the clip's rig does not have")
        j = target.index(t)
        out[j], how[j] = index[s], "map"
    used = set(out[out >= 0].tolist())
    return JointMap(out, how, list(target), list(source), [n for k, n in enumerate(source) if k not in used])


def _rotations(world: np.ndarray) -> np.ndarray:
    """Unit quaternions of (..., 4, 4) world matrices (any uniform scale taken out)."""
    return polar(world)[1]


def _hip(skeleton: Skeleton, joints: JointMap) -> int:
    """The target joint whose translation travels: the shallowest matched joint (the hips, usually the root)."""
    depth = joint_depths(skeleton.parents)
    matched = np.nonzero(joints.source >= 0)[0]
    if not len(matched):
        raise EngineError(f"no joint of the clip's rig ({listed(joints.source_names, 4)}) matches one of the target's "
                          f"({listed(joints.target_names, 4)}) by name; a map says which is which (retarget --map)")
    return int(matched[np.argmin(depth[matched])])


def source_hip_height(source: Skeleton, world: np.ndarray, hip: int) -> tuple[np.ndarray, float]:
    """The source hips' rest position and height: from its bind pose, or, when that pose has no size (every base
    translation 0), from the clip's first frame."""
    joints = source.bind_world[:, :3, 3]
    size = float(np.ptp(joints, axis=0).max()) if len(joints) > 1 else 0.0
    rest = source.bind_world[hip, :3, 3] if size > 0 else world[0, hip, :3, 3]
    return rest, float(rest[1])


def _spine_child(skeleton: Skeleton, hip: int) -> int | None:
    """The hip's child with the most joints below it: where the spine goes (the legs are smaller subtrees)."""
    parents = np.asarray(skeleton.parents)
    size = np.ones(len(parents), np.int64)
    for j in range(len(parents) - 1, -1, -1):
        if parents[j] >= 0:
            size[parents[j]] += size[j]
    children = np.flatnonzero(parents == hip)
    return int(children[np.argmax(size[children])]) if len(children) else None


def up_rotation(skeleton: Skeleton, hip: int, world: np.ndarray | None = None) -> np.ndarray:
    """The 4x4 rotation that turns the rig's up (from its hips to its spine, in its bind pose, or in ``world``'s
    first frame when the bind pose has no size) onto +y: the identity for a Y-up rig."""
    spine = _spine_child(skeleton, hip)
    joints = skeleton.bind_world if world is None else world[0]
    if spine is None:
        return np.eye(4)
    up = joints[spine, :3, 3] - joints[hip, :3, 3]
    if np.linalg.norm(up) < 1e-9:
        return np.eye(4)
    up = up / np.linalg.norm(up)
    if up[1] > 0.9:  # a Y-up rig (a spine leaning forward is still up): kept as it is
        return np.eye(4)
    axis = np.cross(up, [0.0, 1.0, 0.0])
    sin, cos = float(np.linalg.norm(axis)), float(up[1])
    out = np.eye(4)
    if sin < 1e-9:  # upside down: half a turn about x
        out[:3, :3] = np.diag([1.0, -1.0, -1.0])
        return out
    k = axis / sin
    cross = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    out[:3, :3] = np.eye(3) + sin * cross + (1 - cos) * cross @ cross
    return out


def standing_pose(skeleton: Skeleton, world: np.ndarray, arms: bool = True) -> np.ndarray | None:
    """The rig's reference pose for carrying turns from one rig to another: its bind pose ``world`` (J,4,4, Y up) stood
    up straight, each leg's knee unbent and the leg pointing down (the foot as it is bound, flat), each arm's elbow
    unbent and the arm held out level to its side (the hand and fingers turned with it). Turns measured from it are
    alike on rigs bound in a crouch or a boxer's guard and rigs bound in a T-pose or an A-pose: what Unity's humanoid
    "muscle space" does (``arms=False``: the arms as bound, for a rig carried to or from one whose arms are not found).
    None when no legs are found, or a leg has no length (a bind pose with no size)."""
    out = world.copy()
    position = world[:, :3, 3]
    legs = _any_leg_chains(skeleton)
    if not legs or any(min(np.linalg.norm(position[k] - position[h]), np.linalg.norm(position[a] - position[k])) < 1e-9
                       for h, k, a in legs):
        return None
    for hip, knee, ankle in legs:
        _straighten(out, world, skeleton.parents, (hip, knee, ankle), np.array([0.0, -1.0, 0.0]), carry_end=False)
    chains = arm_chains(skeleton) if arms else []
    if len(chains) == 2:
        (left, *_), (right, *_) = chains
        side = (position[left] - position[right]) * [1.0, 0.0, 1.0]
        if np.linalg.norm(side) > 1e-9:
            side /= np.linalg.norm(side)
            for chain, outward in zip(chains, (side, -side), strict=True):
                _straighten(out, world, skeleton.parents, chain, outward, carry_end=True)
    return out


def _straighten(out: np.ndarray, world: np.ndarray, parents: np.ndarray, chain: tuple[int, int, int],
                direction: np.ndarray, carry_end: bool) -> None:
    """Limb ``chain`` (root, middle, end joints) of ``out`` unbent at its middle and its root turned so that it points
    along ``direction``; with ``carry_end`` the end joint and all below it turn with the limb, else they keep
    ``world``'s turns."""
    root, middle, end = chain
    position = world[:, :3, 3]
    upper, lower = position[middle] - position[root], position[end] - position[middle]
    if np.linalg.norm(upper) < 1e-9 or np.linalg.norm(lower) < 1e-9:
        return
    unbend = quat_to_matrix(rotation_between(lower, upper))  # (the least turn of one onto the other)
    point = quat_to_matrix(rotation_between(upper, direction))
    out[root, :3, :3] = point @ world[root, :3, :3]
    out[middle, :3, :3] = point @ unbend @ world[middle, :3, :3]
    if carry_end:
        for j in descendants(parents, end):
            out[j, :3, :3] = point @ unbend @ world[j, :3, :3]


def leg_length(skeleton: Skeleton, world: np.ndarray) -> float:
    """The rig's mean leg length, hip to knee to ankle, in ``world`` (0 when no legs are found)."""
    chains = _any_leg_chains(skeleton)
    if not chains:
        return 0.0
    p = world[:, :3, 3]
    return float(np.mean([np.linalg.norm(p[k] - p[h]) + np.linalg.norm(p[a] - p[k]) for h, k, a in chains]))


def _lowest(world: np.ndarray) -> float:
    """The lowest joint's height: where a rig's ground is."""
    return float(world[..., 1, 3].min())


def retarget(clip: AnimationClip, source: Skeleton, target: Skeleton, mapping: dict[str, str] | None = None,
             keep_feet: bool = True, name: str | None = None,
             soles: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[AnimationClip, JointMap]:
    """``clip`` (of the ``source`` rig) as a clip of the ``target`` rig, and the joint map used.

    The source is first turned Y-up (its hips-to-spine direction), its hips' path carried in the target's units
    (the ratio of the hip heights above each rig's ground) from where the target's bind pose stands. With
    ``keep_feet`` (the default) the target's feet touch its ground where the source's touch theirs: the hips are
    moved up or down so that the lowest foot in contact stands at its bind height, and each contact foot is held
    there by two-bone IK. ``soles`` (:func:`sole_points`): the target's skin on its feet, so that its lowest point, not
    its lowest joint, is what stands on the ground (a toe pitched down reaches below its joint)."""
    joints = match_joints(target.names, source.names, mapping, target, source)
    clip = clip.reordered(source.names)
    frames = clip.num_frames
    hip = _hip(target, joints)
    s_hip = int(joints.source[hip])
    s_world = world_from_local(clip.frame_matrices(), source.parents)  # (F,Js,4,4)
    size = float(np.ptp(source.bind_world[:, :3, 3], axis=0).max()) if len(source) > 1 else 0.0
    up = up_rotation(source, s_hip, None if size > 0 else s_world)
    s_world = up @ s_world
    s_bind_world = up @ source.bind_world
    s_rot = _rotations(s_world)
    arms = len(arm_chains(source)) == 2 and len(arm_chains(target)) == 2
    s_standing = standing_pose(source, s_bind_world, arms)
    t_standing = standing_pose(target, target.bind_world, arms)
    if s_standing is None or t_standing is None:  # (turns carried from standing to standing where both can stand)
        s_standing, t_standing = s_bind_world, target.bind_world
    s_bind = _rotations(s_standing)
    t_bind = _rotations(t_standing)
    s_ground = _lowest(s_bind_world) if size > 0 else _lowest(s_world[:1])
    s_rest = s_bind_world[s_hip, :3, 3] if size > 0 else s_world[0, s_hip, :3, 3]
    s_height = float(s_rest[1] - s_ground)
    t_rest = target.bind_world[hip, :3, 3]
    t_ground = _lowest(target.bind_world)
    s_leg = leg_length(source, s_bind_world if size > 0 else s_world[0])
    t_leg = leg_length(target, target.bind_world)
    if s_leg > 1e-6 and t_leg > 1e-6:  # legs measure a rig whatever pose it is bound in (a crouch, a T-pose)
        scale = t_leg / s_leg
    else:
        scale = float((t_rest[1] - t_ground) / s_height) if abs(s_height) > 1e-6 else 1.0
    bind_t, bind_q, _ = polar(target.bind_local)
    world_q = np.zeros((frames, len(target), 4))
    world = np.zeros((frames, len(target), 4, 4))
    local_t = np.repeat(bind_t[None], frames, axis=0)
    local_q = np.zeros((frames, len(target), 4))
    conj = np.array([-1.0, -1.0, -1.0, 1.0])
    for j, p in enumerate(target.parents):
        parent_q = world_q[:, p] if p >= 0 else np.tile([0.0, 0.0, 0.0, 1.0], (frames, 1))
        s = joints.source[j]
        if s >= 0:  # the source's world turn since its bind pose, on the target's bind orientation
            delta = quat_multiply(s_rot[:, s], s_bind[s] * conj)
            world_q[:, j] = quat_multiply(delta, t_bind[j])
        else:
            world_q[:, j] = quat_multiply(parent_q, bind_q[j])
        local_q[:, j] = quat_multiply(parent_q * conj, world_q[:, j])
        parent_world = world[:, p] if p >= 0 else np.tile(np.eye(4), (frames, 1, 1))
        if j == hip:  # the hips travel as the source's do, scaled to this rig's size, from its bind pose's place
            path = s_world[:, s_hip, :3, 3]
            position = np.empty_like(path)
            position[:, 1] = t_ground + scale * (path[:, 1] - s_ground)
            position[:, [0, 2]] = t_rest[[0, 2]] + scale * (path[:, [0, 2]] - s_rest[[0, 2]])
            local_t[:, j] = np.einsum("fij,fj->fi", invert_affine(parent_world)[:, :3, :3], position) + \
                invert_affine(parent_world)[:, :3, 3]
        world[:, j] = parent_world @ compose(local_t[:, j], local_q[:, j], 1.0)
    out = AnimationClip(name or clip.name, clip.fps, local_t, _hemisphere(local_q), np.ones((frames, len(target))),
                        list(target.names))
    if keep_feet:
        def carry(points: np.ndarray) -> np.ndarray:  # a source point as the hips' path is carried
            moved = np.empty_like(points)
            moved[:, 1] = t_ground + scale * (points[:, 1] - s_ground)
            moved[:, [0, 2]] = t_rest[[0, 2]] + scale * (points[:, [0, 2]] - s_rest[[0, 2]])
            return moved
        ground_feet(out, target, world, s_world, joints, hip, carry, soles)
        plant_feet(out, target, world, s_world, joints, carry, soles)
    warn_if_astray(out, target, hip, s_world, s_hip, source, name or clip.name)
    return out, joints


def _contacts(target: Skeleton, s_world: np.ndarray, joints: JointMap) -> list[tuple[tuple[int, int, int], np.ndarray]]:
    """Each target leg chain whose ankle has a source, with the frames its source ankle is in contact."""
    out = []
    for chain in _any_leg_chains(target):
        s_ankle = int(joints.source[chain[2]])
        if s_ankle < 0:
            continue
        height = s_world[:, s_ankle, 1, 3]
        out.append((chain, height <= height.min() + CONTACT_HEIGHT))
    return out


def _any_leg_chains(skeleton: Skeleton) -> list[tuple[int, int, int]]:
    """The legs by name, else as :func:`engine.animation.legs.find_legs` finds them from the bind pose."""
    from engine.animation.legs import find_legs
    return leg_chains(skeleton) or [tuple(c) for c in find_legs(skeleton).chains]


def ground_feet(clip: AnimationClip, target: Skeleton, world: np.ndarray, s_world: np.ndarray, joints: JointMap,
                hip: int, carry=None, soles: tuple[np.ndarray, np.ndarray] | None = None) -> None:
    """Move the hips up or down, frame by frame, so that the highest target foot whose source ankle is in contact
    touches the ground as it does in the bind pose (its lowest joint, the ankle or a toe, or with ``soles`` its skin's
    lowest point, at its bind height; between contacts the move is interpolated): no sinking, no floating, and the
    legs can reach their plants. ``world`` follows."""
    legs = _contacts(target, s_world, joints)
    if not legs:
        return
    frames = clip.num_frames
    need = np.full(frames, np.inf)
    for (leg_hip, knee, ankle), contact in legs:
        foot = descendants(target.parents, ankle)  # the ankle, the toes below it: the lowest of them is what touches
        deficit = _foot_low(target.bind_world[None], foot, soles)[0] - _foot_low(world, foot, soles)
        if carry is not None:  # and low enough for the leg to reach where its foot will be planted
            s_ankle = int(joints.source[ankle])
            goal = world[:, ankle, :3, 3].copy()
            goal[:, [0, 2]] = carry(s_world[:, s_ankle, :3, 3])[:, [0, 2]]
            goal[:, 1] += deficit
            reach = 0.999 * (np.linalg.norm(target.bind_world[knee, :3, 3] - target.bind_world[leg_hip, :3, 3])
                             + np.linalg.norm(target.bind_world[ankle, :3, 3] - target.bind_world[knee, :3, 3]))
            across = np.linalg.norm(world[:, leg_hip, [0, 2], 3] - goal[:, [0, 2]], axis=1)
            room = np.sqrt(np.maximum(reach**2 - across**2, 0.0))
            deficit = np.minimum(deficit, goal[:, 1] + room - world[:, leg_hip, 1, 3])
        need = np.where(contact, np.minimum(need, deficit), need)  # down to the foot that floats most: the IK
        # bends the knee of one that would then sink (a leg can always shorten, never lengthen)
    known = np.isfinite(need)
    if not known.any():
        return
    offset = np.interp(np.arange(frames), np.flatnonzero(known), need[known])
    below = descendants(target.parents, hip)
    world[:, below, 1, 3] += offset[:, None]
    parent = target.parents[hip]
    above = world[:, parent, :3, :3] if parent >= 0 else np.tile(np.eye(3), (frames, 1, 1))
    clip.translations[:, hip] += np.einsum("fji,fj->fi", above, np.column_stack([np.zeros(frames), offset,
                                                                                  np.zeros(frames)]))
    clip.__dict__.pop("packed_tracks", None)


def warn_if_astray(clip: AnimationClip, target: Skeleton, hip: int, s_world: np.ndarray, s_hip: int,
                   source: Skeleton, name: str) -> None:
    """Warn of a result whose hips leave the target's height range by more than its body length, or lie flat
    where the source's stand (naming the joint and the frame)."""
    import warnings
    world = world_from_local(clip.frame_matrices(), target.parents)
    body = float(np.ptp(target.bind_world[:, :3, 3], axis=0).max()) or 1.0
    height = world[:, hip, 1, 3]
    rest = target.bind_world[hip, 1, 3]
    away = np.abs(height - rest)
    if away.max() > body:
        frame = int(np.argmax(away))
        warnings.warn(f"{name}: the hips ({target.names[hip]}) leave the target's height by {away[frame]:.0f} cm at "
                      f"frame {frame} (its body is {body:.0f} cm): is the source in other units, or another up axis?",
                      stacklevel=3)
    t_spine, s_spine = _spine_child(target, hip), _spine_child(source, s_hip)
    if t_spine is None or s_spine is None:
        return
    def tilt(w, a, b):
        d = w[:, b, :3, 3] - w[:, a, :3, 3]
        return d[:, 1] / np.maximum(np.linalg.norm(d, axis=1), 1e-12)
    flat = (tilt(world, hip, t_spine) < 0.5) & (tilt(s_world, s_hip, s_spine) > 0.8)
    if flat.any():
        frame = int(np.argmax(flat))
        warnings.warn(f"{name}: the spine ({target.names[t_spine]}) lies flat at frame {frame} where the source's "
                      "stands upright", stacklevel=3)


def _hemisphere(q: np.ndarray) -> np.ndarray:
    """Quaternions made continuous over frames (each in the hemisphere of the one before), for smooth slerps."""
    q = q.copy()
    for f in range(1, len(q)):
        flip = np.sum(q[f] * q[f - 1], axis=-1) < 0
        q[f, flip] *= -1
    return q


LEGS = (("LeftUpLeg", "LeftLeg", "LeftFoot"), ("RightUpLeg", "RightLeg", "RightFoot"))
ARMS = (("LeftArm", "LeftForeArm", "LeftHand"), ("RightArm", "RightForeArm", "RightHand"))


def leg_chains(skeleton: Skeleton) -> list[tuple[int, int, int]]:
    """(hip, knee, ankle) joint indices of each leg, found by name (the Mixamo names and their kin, or a humanoid
    part's in another convention; a rig's legs by its shape are :func:`engine.animation.legs.find_legs`', which
    knows which joints move the skin)."""
    return _chains(skeleton, LEGS, shape=False)


def arm_chains(skeleton: Skeleton) -> list[tuple[int, int, int]]:
    """(shoulder, elbow, wrist) joint indices of each arm, left then right, found by name, or by the rig's shape
    where its names say little."""
    return _chains(skeleton, ARMS, shape=True)


def _chains(skeleton: Skeleton, limbs, shape: bool) -> list[tuple[int, int, int]]:
    by_norm = {normalised(n): k for k, n in enumerate(_without_common_prefix(skeleton.names))}
    by_part = humanoid_parts(skeleton.names, skeleton if shape else None)[0]  # (Unreal's thigh_l, Biped's, …; or by shape)
    chains = []
    for leg in limbs:
        found = [by_norm.get(normalised(n), by_part.get(n)) for n in leg]
        if None not in found:
            chains.append(tuple(found))
    return chains


def plant_feet(clip: AnimationClip, target: Skeleton, world: np.ndarray, s_world: np.ndarray, joints: JointMap,
               carry=None, soles: tuple[np.ndarray, np.ndarray] | None = None) -> None:
    """While a source ankle is in contact, put the target's where the source's goes, carried as the hips' path is
    (``carry``: source world points → target world points; a planted foot of a clip that travels stays still, one of
    an in-place cycle slides back as its source's does), its lowest joint (the ankle or a toe) on the ground as in
    the bind pose; a foot in the air whose lowest joint would go under that height is lifted to it, where it is. The
    leg is solved by two-bone IK (the knee bends towards where it pointed, the foot keeps its orientation). ``world``
    and ``s_world`` (F,J,4,4): the clip's joints on the target and the source clip's on its
    own rig (the legs are separate chains, so solving one leaves the other's world matrices as they are)."""
    for (hip, knee, ankle), contact in _contacts(target, s_world, joints):
        s_ankle = int(joints.source[ankle])
        foot = descendants(target.parents, ankle)
        lift = _foot_low(target.bind_world[None], foot, soles)[0] - _foot_low(world, foot, soles)  # (> 0: too low)
        sinking = ~contact & (lift > 0)  # a foot in the air that would go under the floor: lifted onto it, where it is
        solved = contact | sinking
        if not solved.any():
            continue
        goal = world[:, ankle, :3, 3].copy()
        if carry is not None:
            goal[contact, 0:3:2] = carry(s_world[:, s_ankle, :3, 3])[contact][:, [0, 2]]
        goal[solved, 1] += lift[solved]
        pole = world[:, knee, :3, 3] + (world[:, knee, :3, 3] - 0.5 * (world[:, hip, :3, 3] + world[:, ankle, :3, 3]))
        q_hip, q_knee = two_bone_rotations(world[:, hip, :3, 3], world[:, knee, :3, 3], world[:, ankle, :3, 3], goal, pole)
        q_hip[~solved] = [0.0, 0.0, 0.0, 1.0]
        q_knee[~solved] = [0.0, 0.0, 0.0, 1.0]
        parent = target.parents[hip]
        above = world[:, parent, :3, :3] if parent >= 0 else np.tile(np.eye(3), (clip.num_frames, 1, 1))
        for joint, q in zip((hip, knee, ankle), chain_locals(above, world[:, hip, :3, :3], world[:, knee, :3, :3],
                                                              world[:, ankle, :3, :3], q_hip, q_knee), strict=True):
            clip.rotations[:, joint] = _hemisphere(q)
    clip.__dict__.pop("packed_tracks", None)  # the tracks changed


def sole_points(target: Skeleton, points: np.ndarray, owners: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The skin's points that the target's feet carry (``points`` (P,3) in the bind pose, each with ``owners`` (P,),
    its heaviest joint's index; those whose joint is an ankle of a leg chain or a joint below it), as their joints
    and their places in those joints' bind frames: what :func:`retarget` keeps on the ground instead of the joints."""
    feet = sorted({j for _, _, ankle in _any_leg_chains(target) for j in descendants(target.parents, ankle)})
    keep = np.isin(owners, feet)
    at = owners[keep]
    local = np.einsum("pij,pj->pi", np.linalg.inv(target.bind_world[at]),
                      np.column_stack([points[keep], np.ones(int(keep.sum()))]))[:, :3]
    return at, local


def _foot_low(world: np.ndarray, foot, soles) -> np.ndarray:
    """(F,) how high a foot (its joints ``foot``) reaches down in each of ``world``'s frames (F,J,4,4): the lowest of
    the skin points it carries (``soles``), or, without them, its lowest joint."""
    if soles is not None:
        on = np.isin(soles[0], foot)
        if on.any():
            at, local = soles[0][on], soles[1][on]
            return (np.einsum("fpk,pk->fp", world[:, at, 1, :3], local) + world[:, at, 1, 3]).min(axis=1)
    return world[:, foot, 1, 3].min(axis=1)


__all__ = ["JointMap", "match_joints", "normalised", "retarget", "plant_feet", "ground_feet", "sole_points", "leg_chains",
           "up_rotation"]
