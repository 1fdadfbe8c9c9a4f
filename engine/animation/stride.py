"""How fast a locomotion clip moves: measured from its feet, so that what you see matches what moves.

An in-place cycle slides its planted foot backwards; a character moved forwards at that foot's speed keeps
the foot still in the world. :func:`stride_speed` poses every frame, takes the lower foot as the planted
one while it is on the ground, and returns its backward speed (the stride distance over the stance time)
and the direction of travel.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from engine.animation.clip import AnimationClip, Skeleton
from engine.animation.pose import Pose

CONTACT_HEIGHT = 1.0  # cm above the foot's lowest point: still touching the ground ...
CONTACT_SHARE = 0.04  # ... or this share of how high the feet lift, if more (a mocap foot rolls as it plants)


@dataclass(frozen=True)
class Stride:
    """A cycle's body speed (cm/s) and its direction of travel (unit, horizontal, in the character's frame)."""

    speed: float
    forward: np.ndarray


def foot_paths(clip: AnimationClip, skeleton: Skeleton, feet: tuple[str, str]) -> np.ndarray:
    """(F,2,3) world positions of the two foot joints at every frame, the character at the origin."""
    pose, out = Pose(skeleton), np.zeros((clip.num_frames, 2, 3))
    index = [skeleton.index(f) for f in feet]
    for f in range(clip.num_frames):
        pose.sample(clip, float(f))
        pose.compute(np.eye(4))
        out[f] = pose.world[index, :3, 3]
    return out


def stride_speed(clip: AnimationClip, skeleton: Skeleton, feet: tuple[str, str] = ("LeftFoot", "RightFoot")) -> Stride:
    """The speed at which the clip's planted foot stays still (0 for a clip that does not step)."""
    paths = foot_paths(clip, skeleton, feet)
    planted = np.argmin(paths[:, :, 1], axis=1)  # the lower foot, when it is on the ground (a run has flights)
    height = paths[np.arange(clip.num_frames), planted, 1]
    contact = max(CONTACT_HEIGHT, CONTACT_SHARE * float(np.ptp(paths[:, :, 1])))
    grounded = height <= paths[:, :, 1].min() + contact
    step = (np.roll(paths, -1, axis=0) - paths) * clip.fps  # velocity, frame to next (the cycle wraps)
    frames = np.arange(clip.num_frames)
    same = (planted == np.roll(planted, -1)) & grounded & np.roll(grounded, -1)  # and not where it changes
    velocity = step[frames, planted][same][:, [0, 2]]
    if not len(velocity):
        return Stride(0.0, np.array([0.0, 0.0, 1.0]))
    mean = -velocity.mean(axis=0)  # the body moves opposite to the planted foot
    speed = float(np.linalg.norm(mean))
    if speed < 1.0:  # under 1 cm/s: a clip that stands
        return Stride(0.0, np.array([0.0, 0.0, 1.0]))
    return Stride(speed, np.array([mean[0], 0.0, mean[1]]) / speed)
