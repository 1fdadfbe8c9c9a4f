"""A skeleton and a clip of it as an HTR file (the lab's format): what ``retarget`` and the editor write.

The base pose is the skeleton's bind pose; each frame holds the joint's local pose relative to it
(translation minus the base's, ``R(base)^-1 · R(frame)``), in mm and ZYX degrees, one scale per joint.
Read back with :meth:`AnimationClip.from_htr`, it gives the clip's local poses again (to the text's 6 decimals).
"""

from __future__ import annotations

import numpy as np

from engine.animation.clip import AnimationClip, Skeleton
from engine.formats.htr import HTRFile
from engine.maths import matrix_to_euler, polar, quat_multiply, quat_to_matrix

ORDER = "ZYX"
HEADER = {"FileType": "htr", "DataType": "HTRS", "FileVersion": "1", "EulerRotationOrder": ORDER,
          "CalibrationUnits": "mm", "RotationUnits": "Degrees", "GlobalAxisofGravity": "Y", "BoneLengthAxis": "Y",
          "ScaleFactor": "1.00"}


def clip_to_htr(skeleton: Skeleton, clip: AnimationClip) -> HTRFile:
    """``clip`` (any joint order; every joint of ``skeleton`` needed) on ``skeleton``'s bind pose as an HTR."""
    clip = clip.reordered(skeleton.names)
    base_t, base_q, _ = polar(skeleton.bind_local)
    frame_q = quat_multiply(base_q[None] * np.array([-1.0, -1.0, -1.0, 1.0]), clip.rotations)
    frames = np.zeros((len(skeleton), clip.num_frames, 7))
    frames[..., :3] = np.swapaxes(clip.translations - base_t[None], 0, 1) * 10.0  # cm → mm
    frames[..., 3:6] = np.swapaxes(matrix_to_euler(quat_to_matrix(frame_q), ORDER), 0, 1)
    frames[..., 6] = np.swapaxes(clip.scales, 0, 1)
    base = np.zeros((len(skeleton), 7))
    base[:, :3] = base_t * 10.0
    base[:, 3:6] = matrix_to_euler(quat_to_matrix(base_q), ORDER)
    base[:, 6] = np.linalg.norm(base_t, axis=1) * 10.0
    return HTRFile(list(skeleton.names), [skeleton.names[p] if p >= 0 else None for p in skeleton.parents], base,
                   frames, np.arange(clip.num_frames), dict(HEADER, DataFrameRate=f"{clip.fps:g}"))
