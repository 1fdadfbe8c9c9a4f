"""Humanoid parts found from a rig's shape where its names say nothing (``joint12``, ``leg_joint_L_1``): the legs
from the bind pose (:func:`engine.animation.legs.legs_from_pose`), the hips where they meet, the spine up to the
highest joint, the arms where two chains leave it to either side, each out to the hand where the fingers part. The
same parts, by Mixamo's names, as :func:`engine.animation.humanoid_names.humanoid_index` gives from names.
"""

from __future__ import annotations

import numpy as np

from engine.animation.clip import Skeleton, ancestors
from engine.animation.humanoid_names import humanoid_index

SIDEWAYS = 0.05  # of the height: how far to its side an arm's chain reaches beyond the joint it leaves
STRUCTURE_BELOW = 8  # a rig whose names give fewer humanoid parts has them found from its shape as well


def humanoid_parts(names: list[str], rig: Skeleton | None) -> tuple[dict[str, int], set[str]]:
    """A rig's humanoid parts by name, and where its names give fewer than :data:`STRUCTURE_BELOW`, from its shape
    (:func:`structural_parts`); with the parts its shape gave."""
    parts = humanoid_index(names)
    if rig is None or len(parts) >= STRUCTURE_BELOW:
        return parts, set()
    found = {part: j for part, j in structural_parts(rig).items() if part not in parts and j not in parts.values()}
    return {**parts, **found}, set(found)


def _children(parents: np.ndarray) -> dict[int, list[int]]:
    out: dict[int, list[int]] = {j: [] for j in range(len(parents))}
    for j, p in enumerate(parents):
        if p >= 0:
            out[int(p)].append(j)
    return out


def _reach(parents: np.ndarray, world: np.ndarray) -> np.ndarray:
    """(J,3) per joint, the highest y, the largest x and the smallest x of it and every joint below it (one pass from
    the leaves up: parents come before children)."""
    reach = np.column_stack([world[:, 1], world[:, 0], world[:, 0]])
    for j in range(len(parents) - 1, -1, -1):
        p = parents[j]
        if p >= 0:
            reach[p, :2] = np.maximum(reach[p, :2], reach[j, :2])
            reach[p, 2] = min(reach[p, 2], reach[j, 2])
    return reach


def _arm(start: int, children: dict[int, list[int]], side: np.ndarray) -> list[int]:
    """The chain from ``start`` out to the hand: each step to the child reaching farthest to the side (``side``: how
    far each joint's subtree reaches that way), the hand being the first joint whose children part (fingers) or
    whose only child ends the chain."""
    chain, joint = [start], start
    while True:
        kids = children[joint]
        if not kids or len(kids) >= 2 or not children[kids[0]]:
            return chain
        joint = max(kids, key=lambda c: side[c])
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
    top, most_x, least_x = _reach(parents, world).T

    out: dict[str, int] = {}
    for side, (hip, knee, ankle) in zip(("Left", "Right"), legs.chains, strict=True):
        out.update({side + "UpLeg": hip, side + "Leg": knee, side + "Foot": ankle})
        toes = children[ankle]
        if len(toes) == 1 and children[toes[0]]:  # (a toe with its own end beyond it)
            out[side + "ToeBase"] = toes[0]
    right_above = set(ancestors(parents, legs.chains[1][0]))
    hips = next((j for j in ancestors(parents, legs.chains[0][0]) if j in right_above), None)
    if hips is None:
        return {}
    out["Hips"] = hips
    path, joint = [], hips  # up the spine: each step to the child holding the highest joint
    while children[joint]:
        joint = max(children[joint], key=lambda c: top[c])
        path.append(joint)
    if not path or path[0] in (legs.chains[0][0], legs.chains[1][0]):
        return out
    for k, joint in enumerate(path):
        side_kids = [c for c in children[joint] if k + 1 >= len(path) or c != path[k + 1]]
        if len(side_kids) < 2:
            continue
        left = max(side_kids, key=lambda c: most_x[c])
        right = min(side_kids, key=lambda c: least_x[c])
        x = world[joint, 0]
        if left != right and most_x[left] > x + SIDEWAYS * height and least_x[right] < x - SIDEWAYS * height:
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
    for side, start, reach in (("Left", left, most_x), ("Right", right, -least_x)):
        chain = _arm(start, children, reach)
        if len(chain) >= 3:
            out.update({side + "Hand": chain[-1], side + "ForeArm": chain[-2], side + "Arm": chain[-3]})
            if len(chain) >= 4:
                out[side + "Shoulder"] = chain[-4]
    return out
