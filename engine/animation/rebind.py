"""A skeleton's bind pose taken from another file of the same rig (``--bind-pose FILE``).

Some exporters write a base pose that is no bind pose (every ``[BasePosition]`` translation 0, the offsets in
the frames). The clip's frames are whole local poses (base + frame), so they play on any skeleton with the
same joints: only ``T_j^Bind`` has to come from elsewhere. :func:`rebind` keeps the skeleton's joints and
hierarchy and gives each joint the bind world transform that the other file has for the joint of that name.
"""

from __future__ import annotations

import numpy as np

from engine.animation.clip import Skeleton
from engine.animation.retarget import match_joints
from engine.errors import MismatchError, listed
from engine.maths import invert_affine


def rebind(skeleton: Skeleton, bind: Skeleton, source: str = "the bind-pose file") -> Skeleton:
    """``skeleton`` with the bind pose of ``bind`` (joints matched by name, exactly or as retargeting normalises
    them: ``mixamorig:Hips`` is ``Hips``; every joint must be there)."""
    joints = match_joints(skeleton.names, bind.names)
    missing = [n for n, s in zip(skeleton.names, joints.source, strict=True) if s < 0]
    if missing:
        raise MismatchError(f"{source}: the bind-pose file has no joint {listed(missing)} ({len(missing)} of the "
                            f"skeleton's {len(skeleton)} joints): is it the same rig?")
    world = bind.bind_world[joints.source]
    local = np.array([world[j] if p < 0 else invert_affine(world[p]) @ world[j]
                      for j, p in enumerate(skeleton.parents)])
    return Skeleton(list(skeleton.names), skeleton.parents.copy(), local)
