"""4x4 transforms for column vectors, ``M = T @ R @ S``: compose, decompose, invert."""

from __future__ import annotations

import numpy as np

from engine.maths.rotation import matrix_to_quat, quat_to_matrix


def compose(translation, rotation, scale=1.0) -> np.ndarray:
    """``T @ R @ S``; ``rotation`` is a quaternion (..., 4) or a matrix (..., 3, 3); scale scalar or (..., 3)."""
    translation = np.asarray(translation, dtype=np.float64)
    rotation = np.asarray(rotation, dtype=np.float64)
    r = quat_to_matrix(rotation) if rotation.shape[-1] == 4 else rotation
    scale = np.asarray(scale, dtype=np.float64)
    if scale.ndim == 0 or scale.shape[-1] != 3:
        scale = np.repeat(scale[..., None], 3, axis=-1)
    shape = np.broadcast_shapes(translation.shape[:-1], r.shape[:-2], scale.shape[:-1])
    m = np.zeros(shape + (4, 4))
    m[..., :3, :3] = r * scale[..., None, :]
    m[..., :3, 3] = translation
    m[..., 3, 3] = 1.0
    return m


def decompose(m) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Translation (..., 3), unit quaternion (..., 4) and per-axis scale (..., 3) of ``T @ R @ S`` matrices."""
    m = np.asarray(m, dtype=np.float64)
    linear = m[..., :3, :3]
    scale = np.linalg.norm(linear, axis=-2)
    det = np.linalg.det(linear)
    scale = scale * np.where(det < 0, -1.0, 1.0)[..., None]  # a mirror is carried by the x scale
    scale[..., 1:] = np.abs(scale[..., 1:])
    safe = np.where(np.abs(scale) < 1e-12, 1.0, scale)
    rot = linear / safe[..., None, :]
    return m[..., :3, 3].copy(), matrix_to_quat(rot), scale


def invert_affine(m) -> np.ndarray:
    """Inverse of 4x4 affine transforms (any invertible 3x3 part, bottom row 0 0 0 1)."""
    m = np.asarray(m, dtype=np.float64)
    inv = np.zeros_like(m)
    lin_inv = np.linalg.inv(m[..., :3, :3])
    inv[..., :3, :3] = lin_inv
    inv[..., :3, 3] = -np.einsum("...ij,...j->...i", lin_inv, m[..., :3, 3])
    inv[..., 3, 3] = 1.0
    return inv
