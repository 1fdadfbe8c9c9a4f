"""Skeletons and clips (from HTR tracks, or exact from FBX/glTF), the Animator that plays them, retargeting from
another rig, two-bone IK, and the components built on it: feet on uneven ground, a head that looks."""

from engine.animation.animator import Animator
from engine.animation.blend import fade_weight
from engine.animation.clip import AnimationClip, Skeleton
from engine.animation.foot_ik import FootIK
from engine.animation.htr_export import clip_to_htr
from engine.animation.ik import solve_two_bone, two_bone_rotations
from engine.animation.look_at import LookAt
from engine.animation.playback import Playback
from engine.animation.retarget import match_joints, retarget

__all__ = ["AnimationClip", "Skeleton", "Animator", "Playback", "fade_weight", "retarget", "match_joints",
           "two_bone_rotations", "solve_two_bone", "clip_to_htr", "FootIK", "LookAt"]
