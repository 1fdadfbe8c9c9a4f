"""Blending two local poses (translation, rotation, scale per joint): the crossfade between clips."""

from __future__ import annotations

import numpy as np

from engine.maths import slerp

Pose = tuple[np.ndarray, np.ndarray, np.ndarray]


def blend_poses(a: Pose, b: Pose, weight: float) -> Pose:
    """``weight`` 0 gives ``a``, 1 gives ``b``: lerp translations and scales, slerp rotations."""
    ta, qa, sa = a
    tb, qb, sb = b
    return (1 - weight) * ta + weight * tb, slerp(qa, qb, np.full(len(qa), weight)), (1 - weight) * sa + weight * sb


def fade_weight(elapsed: float, duration: float) -> float:
    """Smooth 0 → 1 over ``duration`` seconds (smoothstep)."""
    x = min(max(elapsed / duration, 0.0), 1.0) if duration > 0 else 1.0
    return x * x * (3 - 2 * x)
