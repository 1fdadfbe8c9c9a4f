"""Retargeting: a clip made for one rig, played on another (other names, extra joints, bone lengths, bind
orientations), as three.js's ``SkeletonUtils.retargetClip`` and Unity's Humanoid avatars do.

- **Joint mapping** (:func:`match_joints`): by name exactly, then by a normalised name (case, ``_ - .`` and
  spaces ignored, namespace prefixes such as ``mixamorig:``, ``Character1_`` or ``bombot2_test:`` dropped),
  then from a map (target = source). Target joints with no source keep their bind pose; source joints with
  no target are ignored.
- **Transfer** (:func:`retarget`): each matched joint's world rotation is carried relative to the two rigs'
  bind poses, ``R_t(t) = R_s(t) · R_s(bind)^-1 · R_t(bind)``, so rigs whose joints are oriented differently in
  bind pose still move the same way in the world. The hips' path is scaled by the ratio of the two rigs'
  hip heights; every other joint keeps the target's bone lengths.
- **Feet** (``keep_feet``): while a source foot is in contact, the target's ankle is held where the contact
  began, at its bind height above the ground, by :mod:`engine.animation.ik`.

A source needs only its rest orientations and its frames: an HTR whose base pose has every translation 0
(offsets in the frames) is a fine source; its hip height is then taken from its first frame.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np

from engine.animation.clip import AnimationClip, Skeleton, world_from_local
from engine.animation.ik import chain_locals, two_bone_rotations
from engine.errors import EngineError, listed
from engine.maths import compose, invert_affine, polar, quat_multiply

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
        ways = {k: self.how.count(k) for k in ("exact", "name", "map") if self.how.count(k)}
        detail = ", ".join(f"{v} {k}" for k, v in ways.items())
        return (f"retargeted: {self.matched} of {len(self.target_names)} joints matched ({detail}); the other "
                f"{len(self.target_names) - self.matched} keep their bind pose; {len(self.unmatched_sources)} source "
                "joints unused")

    def lines(self) -> list[str]:
        """Every target joint and where its motion comes from (``--verbose``)."""
        out = [f"  {t} ← {self.source_names[s]} ({how})" if s >= 0 else f"  {t}: no source, bind pose"
               for t, s, how in zip(self.target_names, self.source, self.how, strict=True)]
        return out + [f"  (unused source joint {n})" for n in self.unmatched_sources]


def match_joints(target: list[str], source: list[str], mapping: dict[str, str] | None = None) -> JointMap:
    """Target joint → source joint, by exact name, then normalised name, then ``mapping`` (target = source)."""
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
    depth = np.zeros(len(skeleton), np.int64)
    for j, p in enumerate(skeleton.parents):
        depth[j] = 0 if p < 0 else depth[p] + 1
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


def retarget(clip: AnimationClip, source: Skeleton, target: Skeleton, mapping: dict[str, str] | None = None,
             keep_feet: bool = False, name: str | None = None) -> tuple[AnimationClip, JointMap]:
    """``clip`` (of the ``source`` rig) as a clip of the ``target`` rig, and the joint map used."""
    joints = match_joints(target.names, source.names, mapping)
    clip = clip.reordered(source.names)
    frames = clip.num_frames
    s_world = world_from_local(clip.frame_matrices(), source.parents)  # (F,Js,4,4)
    s_rot = _rotations(s_world)
    s_bind = _rotations(source.bind_world)
    t_bind = _rotations(target.bind_world)
    hip = _hip(target, joints)
    s_hip = int(joints.source[hip])
    s_rest, s_height = source_hip_height(source, s_world, s_hip)
    t_rest = target.bind_world[hip, :3, 3]
    scale = float(t_rest[1] / s_height) if abs(s_height) > 1e-6 else 1.0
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
        if j == hip:  # the hips travel as the source's do, scaled to this rig's size
            path = s_world[:, s_hip, :3, 3]
            position = np.empty_like(path)
            position[:, 1] = scale * path[:, 1]
            position[:, [0, 2]] = t_rest[[0, 2]] + scale * (path[:, [0, 2]] - s_rest[[0, 2]])
            local_t[:, j] = np.einsum("fij,fj->fi", invert_affine(parent_world)[:, :3, :3], position) + \
                invert_affine(parent_world)[:, :3, 3]
        world[:, j] = parent_world @ compose(local_t[:, j], local_q[:, j], 1.0)
    out = AnimationClip(name or clip.name, clip.fps, local_t, _hemisphere(local_q), np.ones((frames, len(target))),
                        list(target.names))
    if keep_feet:
        plant_feet(out, target, world, s_world, joints)
    return out, joints


def _hemisphere(q: np.ndarray) -> np.ndarray:
    """Quaternions made continuous over frames (each in the hemisphere of the one before), for smooth slerps."""
    q = q.copy()
    for f in range(1, len(q)):
        flip = np.sum(q[f] * q[f - 1], axis=-1) < 0
        q[f, flip] *= -1
    return q


LEGS = (("LeftUpLeg", "LeftLeg", "LeftFoot"), ("RightUpLeg", "RightLeg", "RightFoot"))


def leg_chains(skeleton: Skeleton) -> list[tuple[int, int, int]]:
    """(hip, knee, ankle) joint indices of each leg, found by normalised name (the Mixamo names and their kin)."""
    by_norm = {normalised(n): k for k, n in enumerate(_without_common_prefix(skeleton.names))}
    chains = []
    for leg in LEGS:
        found = [by_norm.get(normalised(n)) for n in leg]
        if None not in found:
            chains.append(tuple(found))
    return chains


def plant_feet(clip: AnimationClip, target: Skeleton, world: np.ndarray, s_world: np.ndarray,
               joints: JointMap) -> None:
    """Hold each target ankle still, at its bind height, while the matching source ankle is in contact; the leg
    is solved by two-bone IK in place (the knee bends towards where it pointed, the foot keeps its orientation).
    ``world`` and ``s_world`` (F,J,4,4): the clip's joints on the target and the source clip's on its own rig (the
    legs are separate chains, so solving one leaves the other's world matrices as they are)."""
    for hip, knee, ankle in leg_chains(target):
        s_ankle = int(joints.source[ankle])
        if s_ankle < 0:
            continue
        height = s_world[:, s_ankle, 1, 3]
        contact = height <= height.min() + CONTACT_HEIGHT
        goal = world[:, ankle, :3, 3].copy()
        start = None
        for f in range(clip.num_frames):
            if contact[f] and start is None:
                start = f
            if not contact[f]:
                start = None
                continue
            goal[f, [0, 2]] = world[start, ankle, [0, 2], 3]
            goal[f, 1] = target.bind_world[ankle, 1, 3]
        pole = world[:, knee, :3, 3] + (world[:, knee, :3, 3] - 0.5 * (world[:, hip, :3, 3] + world[:, ankle, :3, 3]))
        q_hip, q_knee = two_bone_rotations(world[:, hip, :3, 3], world[:, knee, :3, 3], world[:, ankle, :3, 3], goal, pole)
        q_hip[~contact] = [0.0, 0.0, 0.0, 1.0]
        q_knee[~contact] = [0.0, 0.0, 0.0, 1.0]
        parent = target.parents[hip]
        above = world[:, parent, :3, :3] if parent >= 0 else np.tile(np.eye(3), (clip.num_frames, 1, 1))
        for joint, q in zip((hip, knee, ankle), chain_locals(above, world[:, hip, :3, :3], world[:, knee, :3, :3],
                                                              world[:, ankle, :3, :3], q_hip, q_knee), strict=True):
            clip.rotations[:, joint] = _hemisphere(q)
    clip.__dict__.pop("packed_tracks", None)  # the tracks changed


__all__ = ["JointMap", "match_joints", "normalised", "retarget", "plant_feet", "leg_chains"]
