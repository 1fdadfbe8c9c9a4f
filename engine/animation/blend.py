"""The crossfade's weight over time (the blend itself is :meth:`engine.animation.pose.Pose.blend_from`)."""

from __future__ import annotations


def fade_weight(elapsed: float, duration: float) -> float:
    """Smooth 0 → 1 over ``duration`` seconds (smoothstep)."""
    x = min(max(elapsed / duration, 0.0), 1.0) if duration > 0 else 1.0
    return x * x * (3 - 2 * x)
