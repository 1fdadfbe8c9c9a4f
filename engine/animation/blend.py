"""Blending poses: the crossfade's weight over time, the clip being faded out, and masked (per-joint) blends.

The whole-pose blend itself is :meth:`engine.animation.pose.Pose.blend_from` (one compiled call).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from engine.animation.clip import AnimationClip
from engine.animation.playback import Playback
from engine.animation.pose_kernels import masked_blend


def fade_weight(elapsed: float, duration: float) -> float:
    """Smooth 0 → 1 over ``duration`` seconds (smoothstep)."""
    x = min(max(elapsed / duration, 0.0), 1.0) if duration > 0 else 1.0
    return x * x * (3 - 2 * x)


@dataclass
class Crossfade:
    """The clip being faded out: it keeps playing while its weight goes to 0 over ``duration`` seconds."""

    clip: AnimationClip
    playback: Playback
    duration: float
    pose: object  # the Pose it is sampled into
    elapsed: float = 0.0

    def advance(self, dt: float) -> None:
        self.playback.advance(dt)
        self.elapsed += dt

    @property
    def weight(self) -> float:
        """How much of the new pose shows (0 at the start of the fade, 1 at its end)."""
        return fade_weight(self.elapsed, self.duration)

    @property
    def done(self) -> bool:
        return self.elapsed >= self.duration


def blend_masked(pose, other, weights: np.ndarray) -> None:
    """Move ``pose`` towards ``other`` joint by joint: ``weights`` (J,) 0 keeps ``pose``, 1 takes ``other``."""
    masked_blend(pose.trs, other.trs, np.ascontiguousarray(weights, dtype=np.float64))
    pose.dirty = True
