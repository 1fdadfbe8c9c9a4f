"""A rig's legs, found from the rig itself: by name where it is named as Mixamo names it, else by its bind pose.

The feet are the lowest joints that deform the skin, away from the body's middle, one per branch of the
hierarchy (two for a biped, four for a quadruped), whatever their names and wherever their parents are (an IK
rig may hang its feet under the root). A foot's toe is passed over for the joint above it while that is still
near the ground. Where a foot, its parent and theirs descend from hip to knee to ankle, the three are a leg
chain for two-bone IK (:class:`~engine.animation.foot_ik.FootIK`); a foot without one still gives the stride.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from engine.animation.clip import Skeleton, ancestors

LOW = 0.2        # a foot is in the lowest this share of the character's height ...
LEVEL = 0.12     # ... and within this share of it of the lowest foot (a knee left as a leaf is higher)
NEAR_GROUND = 0.1  # a toe's parent still this near the ground is the ankle instead
SIDE = 0.03      # a foot is at least this share of the height away from the body's middle


@dataclass
class Legs:
    """``feet``: one joint per leg, left (+x) first; ``chains``: (hip, knee, ankle) of the legs that have them."""

    feet: list[int] = field(default_factory=list)
    chains: list[tuple[int, int, int]] = field(default_factory=list)


def find_legs(skeleton: Skeleton, deforming: np.ndarray | None = None, floor: float | None = None,
              height: float | None = None) -> Legs:
    """The legs of ``skeleton``: by name (:func:`engine.animation.retarget.leg_chains`) when two are named, else
    from the bind pose. ``deforming``: the joints that move the skin (default all); ``floor`` and ``height``: the
    bind mesh's lowest point and height (default the joints')."""
    from engine.animation.retarget import leg_chains
    named = leg_chains(skeleton)
    if len(named) == 2:
        return Legs([c[2] for c in named], list(named))
    return legs_from_pose(skeleton, deforming, floor, height)


def legs_from_pose(skeleton: Skeleton, deforming: np.ndarray | None = None, floor: float | None = None,
                   height: float | None = None) -> Legs:
    """:func:`find_legs` from the bind pose alone, whatever the joints are called."""
    world = skeleton.bind_world[:, :3, 3]
    parents = np.asarray(skeleton.parents)
    use = np.zeros(len(skeleton), bool)
    use[np.arange(len(skeleton)) if deforming is None else np.asarray(deforming, int)] = True
    y = world[:, 1]
    floor = float(y[use].min()) if floor is None else float(floor)
    height = float(y[use].max() - floor) if height is None else float(height)
    if height <= 0:
        return Legs()
    middle = float(np.median(world[use, 0]))
    chosen: list[int] = []
    for joint in np.argsort(y, kind="stable"):
        joint = int(joint)
        if not use[joint] or y[joint] > floor + LOW * height or abs(world[joint, 0] - middle) < SIDE * height:
            continue
        while parents[joint] >= 0 and use[parents[joint]] and y[parents[joint]] <= floor + NEAR_GROUND * height \
                and abs(world[parents[joint], 0] - middle) >= SIDE * height:
            joint = int(parents[joint])  # a toe: the ankle above it
        if any(joint == c or joint in ancestors(parents, c) or c in ancestors(parents, joint) for c in chosen):
            continue
        if chosen and y[joint] > min(y[c] for c in chosen) + LEVEL * height:
            break
        chosen.append(joint)
        if len(chosen) == 4:
            break
    if len(chosen) % 2:  # legs come in pairs: an odd one out is a tail or a hanging hand
        chosen = chosen[:-1]
    chosen.sort(key=lambda j: -world[j, 0])
    chains = []
    for ankle in chosen:
        knee = int(parents[ankle])
        hip = int(parents[knee]) if knee >= 0 else -1
        if hip >= 0 and y[hip] > y[knee] > y[ankle]:
            chains.append((hip, knee, ankle))
    return Legs(chosen, chains)
