"""Skeletons, clips sampled from HTR tracks, and time-based playback."""

from engine.animation.blend import fade_weight
from engine.animation.clip import AnimationClip, Skeleton
from engine.animation.playback import Playback

__all__ = ["AnimationClip", "Skeleton", "Playback", "fade_weight"]
