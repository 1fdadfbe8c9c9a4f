"""Humanoid parts found from a rig's shape where its names say nothing (``joint12``, ``leg_joint_L_1``): the legs
from the bind pose (:func:`engine.animation.legs.legs_from_pose`), the hips where they meet, the spine up to the
highest joint, the arms where two chains leave it to either side, each out to the hand where the fingers part. The
same parts, by Mixamo's names, as :func:`engine.animation.humanoid_names.humanoid_index` gives from names.
"""

from __future__ import annotations

import numpy as np

from engine.animation.clip import Skeleton, descendants

SIDEWAYS = 0.05  # of the height: how far to its side an arm's chain reaches beyond the joint it leaves


def _children(parents: np.ndarray) -> dict[int, list[int]]:
    out: dict[int, list[int]] = {j: [] for j in range(len(parents))}
    for j, p in enumerate(parents):
        if p >= 0:
            out[int(p)].append(j)
    return out


def _ancestors(parents: np.ndarray, joint: int) -> list[int]:
    out = []
    while parents[joint] >= 0:
        joint = int(parents[joint])
        out.append(joint)
    return out


def _arm(start: int, children: dict[int, list[int]], sign: float, below) -> list[int]:
    """The chain from ``start`` out to the hand: each step to the child reaching farthest to the side (``sign``), the
    hand being the first joint whose children part (fingers) or whose only child ends the chain."""
    chain, joint = [start], start
    while True:
        kids = children[joint]
        if not kids or len(kids) >= 2 or not children[kids[0]]:
            return chain
        joint = max(kids, key=lambda c: (sign * below(c)[:, 0]).max())
        chain.append(joint)


def structural_parts(skeleton: Skeleton) -> dict[str, int]:
    """Humanoid part (Mixamo's name) -> joint index, from the bind pose alone; empty unless two legs are found."""
    from engine.animation.legs import legs_from_pose
    parents = np.asarray(skeleton.parents)
    world = skeleton.bind_world[:, :3, 3]
    legs = legs_from_pose(skeleton)
    if len(legs.chains) != 2:
        return {}
    height = float(np.ptp(world[:, 1])) or 1.0
    children = _children(parents)

    def below(joint: int) -> np.ndarray:
        return world[descendants(parents, joint)]

    out: dict[str, int] = {}
    for side, (hip, knee, ankle) in zip(("Left", "Right"), legs.chains, strict=True):
        out.update({side + "UpLeg": hip, side + "Leg": knee, side + "Foot": ankle})
        toes = children[ankle]
        if len(toes) == 1 and children[toes[0]]:  # (a toe with its own end beyond it)
            out[side + "ToeBase"] = toes[0]
    right_above = set(_ancestors(parents, legs.chains[1][0]))
    hips = next((j for j in _ancestors(parents, legs.chains[0][0]) if j in right_above), None)
    if hips is None:
        return {}
    out["Hips"] = hips
    path, joint = [], hips  # up the spine: each step to the child holding the highest joint
    while children[joint]:
        joint = max(children[joint], key=lambda c: below(c)[:, 1].max())
        path.append(joint)
    if not path or path[0] in (legs.chains[0][0], legs.chains[1][0]):
        return out
    for k, joint in enumerate(path):
        side_kids = [c for c in children[joint] if k + 1 >= len(path) or c != path[k + 1]]
        if len(side_kids) < 2:
            continue
        left = max(side_kids, key=lambda c: below(c)[:, 0].max())
        right = min(side_kids, key=lambda c: below(c)[:, 0].min())
        x = world[joint, 0]
        if left != right and below(left)[:, 0].max() > x + SIDEWAYS * height and \
                below(right)[:, 0].min() < x - SIDEWAYS * height:
            break
    else:
        return out
    spine, after = path[:k + 1], path[k + 1:]
    out["Spine2"] = spine[-1]  # (the arms hang from the chest)
    if len(spine) >= 2:
        out["Spine"] = spine[0]
    if len(spine) >= 3:
        out["Spine1"] = spine[-2]
    if len(after) >= 2:  # (a glTF has no end sites: a leaf above the neck is the head itself)
        out["Neck"], out["Head"] = after[0], after[1]
    elif after:
        out["Head"] = after[0]
    for side, start, sign in (("Left", left, 1.0), ("Right", right, -1.0)):
        chain = _arm(start, children, sign, below)
        if len(chain) >= 3:
            out.update({side + "Hand": chain[-1], side + "ForeArm": chain[-2], side + "Arm": chain[-3]})
            if len(chain) >= 4:
                out[side + "Shoulder"] = chain[-4]
    return out
