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


STRETCH = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))  # the six entries of a symmetric 3x3, as packed


def polar(m) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Translation (..., 3), unit quaternion (..., 4) and symmetric stretch (..., 6) of affine matrices: the
    3x3 part is exactly ``R @ S`` (polar decomposition), ``S`` packed as ``xx yy zz xy xz yz``. Unlike
    :func:`decompose`, any non-uniform scale and shear is kept (a mirror is a negative ``S``)."""
    m = np.asarray(m, dtype=np.float64)
    u, sigma, vt = np.linalg.svd(m[..., :3, :3])
    r = u @ vt
    stretch = np.swapaxes(vt, -1, -2) @ (sigma[..., :, None] * vt)
    flip = np.linalg.det(r) < 0  # R must be a rotation: R S = (-R)(-S)
    r[flip], stretch[flip] = -r[flip], -stretch[flip]
    packed = np.stack([stretch[..., a, b] for a, b in STRETCH], axis=-1)
    return m[..., :3, 3].copy(), matrix_to_quat(r), packed


def unpack_stretch(packed) -> np.ndarray:
    """The symmetric (..., 3, 3) matrices of packed stretches (..., 6)."""
    packed = np.asarray(packed, dtype=np.float64)
    out = np.zeros(packed.shape[:-1] + (3, 3))
    for k, (a, b) in enumerate(STRETCH):
        out[..., a, b] = out[..., b, a] = packed[..., k]
    return out


def invert_affine(m) -> np.ndarray:
    """Inverse of 4x4 affine transforms (any invertible 3x3 part, bottom row 0 0 0 1)."""
    m = np.asarray(m, dtype=np.float64)
    inv = np.zeros_like(m)
    lin_inv = np.linalg.inv(m[..., :3, :3])
    inv[..., :3, :3] = lin_inv
    inv[..., :3, 3] = -np.einsum("...ij,...j->...i", lin_inv, m[..., :3, 3])
    inv[..., 3, 3] = 1.0
    return inv
