"""Forward kinematics from an HTR file, in one place: last week's lab (``python -m engine handout htr``).

:func:`segment_trs` reads a segment's frames into local translation, rotation and scale (base + frame, as
FORMATS.md says), :func:`local_matrices` composes ``T · R · S``, :func:`world_matrices` walks the hierarchy
from parent to child. The HTR loader (:mod:`engine.animation.clip`) uses all three, so a handout whose stubs
are not filled in loads no HTR and says which piece is missing. Plain numpy: the course's reference.
"""

from __future__ import annotations

import numpy as np

from engine.maths import euler_to_quat, quat_multiply, quat_to_matrix


def segment_trs(base: np.ndarray, frames: np.ndarray, order: str, degrees: bool,
                to_cm: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Local pose of segments at their frames, from ``[BasePosition]`` rows ``base`` (J,7: Tx Ty Tz Rx Ry Rz
    BoneLength) and frame rows ``frames`` (F,J,7: Tx Ty Tz Rx Ry Rz BoneScaleFactor).

    Returns translation (F,J,3) in cm (``(base T + frame T) · to_cm``), rotation (F,J,4) unit quaternions x y z w
    (``R(base) · R(frame)``, each Euler triple in ``order``, e.g. ZYX means ``R_z · R_y · R_x``) and the uniform
    scale (F,J) (the frame's BoneScaleFactor)."""
    # lab-solution: begin htr/segment_trs
    translation = (base[None, :, :3] + frames[..., :3]) * to_cm
    rotation = quat_multiply(euler_to_quat(base[None, :, 3:6], order, degrees), euler_to_quat(frames[..., 3:6], order,
                                                                                                degrees))
    return translation, rotation, frames[..., 6].copy()
    # lab-solution: end


def local_matrices(translation: np.ndarray, rotation: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """(..., 4, 4) local matrices ``T · R · S`` (column vectors) of translations (..., 3), unit quaternions
    (..., 4, x y z w) and uniform scales (...)."""
    # lab-solution: begin htr/local_matrices
    m = np.zeros(np.shape(scale) + (4, 4))
    m[..., :3, :3] = quat_to_matrix(rotation) * np.asarray(scale)[..., None, None]
    m[..., :3, 3] = translation
    m[..., 3, 3] = 1.0
    return m
    # lab-solution: end


def world_matrices(local: np.ndarray, parents: np.ndarray) -> np.ndarray:
    """(..., J, 4, 4) world matrices: a root's (parent -1) is its local matrix, every other joint's is its
    parent's world matrix times its own local one. ``parents`` come before their children."""
    # lab-solution: begin htr/world_matrices
    world = np.empty_like(local)
    for j, p in enumerate(parents):
        world[..., j, :, :] = local[..., j, :, :] if p < 0 else world[..., p, :, :] @ local[..., j, :, :]
    return world
    # lab-solution: end
