"""``AnimationSystem``: every :class:`~engine.animation.animator.Animator` of a scene, stepped in the scene's order.

It runs after the movement (the controllers set each Animator's ``speed``) and before the foot IK and the looks,
which read the poses it leaves. Each Animator still advances and samples its own clips, layers and crossfades: the
batch here is the schedule, not yet one compiled call (the :class:`~engine.skinning.crowd.Crowd` poses steady
members in one).
"""

from __future__ import annotations

from engine.animation.animator import Animator
from engine.scene.system import System


class AnimationSystem(System):
    kind = Animator
    name = "animation"

    def claims(self, component) -> bool:
        """Every Animator but those of a :class:`~engine.skinning.crowd.Crowd`'s members (the crowd steps them)."""
        return type(component) is Animator and getattr(component.owner, "crowd", None) is None
