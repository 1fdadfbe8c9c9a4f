"""Framing a character: the bounding box of its skinned mesh over the whole current clip, not one frame."""

from __future__ import annotations

import numpy as np


def clip_bounds(character, samples: int = 24) -> tuple[np.ndarray, np.ndarray]:
    """Lowest and highest corner over ``samples`` frames spread across the current clip (and the joints),
    leaving the character where it was."""
    animator = character.animator
    clip, playback = animator.current, animator.playback
    saved, path, fade = playback.time, character.skinning_path, animator.fade
    animator.fade = None  # the clip itself, not a crossfade from the one before
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for frame in np.unique(np.linspace(0, clip.num_frames - 1, min(samples, clip.num_frames)).round().astype(int)):
        playback.seek_frame(int(frame))
        animator.apply_pose()
        character.computed_pose()
        character.skin_palette()
        points = np.vstack([character.vertices[: character.data.drawn, :3], character.joint_world_matrices()[:, :3, 3]])
        lo, hi = np.minimum(lo, points.min(axis=0)), np.maximum(hi, points.max(axis=0))
    playback.seek_time(saved)
    animator.fade = fade
    animator.apply_pose()
    character.skinning_path = path
    return lo, hi
