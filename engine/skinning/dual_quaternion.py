"""Dual-quaternion skinning (Kavan, Collins, Žára, O'Sullivan 2007/2008), the readable numpy reference.

The lab's equation blends matrices, ``v' = Σ_j w_j M_j v``; a joint twisted 180° then collapses its skin
(the "candy wrapper"). Dual-quaternion skinning blends each joint's rigid motion instead:

    M_j = [R_j | t_j] · S_j                      (polar decomposition: rotation, then scale/shear S_j)
    v_s = (Σ_j w_j S_j) v                        (phase 1: scale and shear, blended linearly)
    b   = Σ_j w_j s_j q̂_j,  q̂_j = q_j + ε ½ t_j q_j   (s_j = ±1: the hemisphere of the heaviest joint)
    v'  = b̂ v_s b̂*,  b̂ = b / |real(b)|          (phase 2: the normalised blend, a rigid motion)

Normals get the blended rotation and are renormalised. ``blend`` (per vertex, 0 to 1) mixes the linear
and dual-quaternion results, as Maya's "weight blended" skinning does. Supported scale: any scale or shear
per joint on the CPU paths (phase 1); the GPU path the same (the scale matrices are uploaded beside the
dual quaternions). The compiled per-vertex forms are :func:`engine.skinning.dq_kernels.dual_quaternion_blend` (the
palette path) and :func:`~engine.skinning.dq_kernels.apply_dual_quaternions` (the tree path's root, after the joints'
terms of :func:`joint_term`).
"""

from __future__ import annotations

import numpy as np

from engine.maths import matrix_to_quat, quat_multiply


def polar(a: np.ndarray, iterations: int = 12) -> np.ndarray:
    """The rotation of each 3x3 ``a = R · S`` (S symmetric), by Newton's iteration ``R ← (R + R^-T) / 2``."""
    r = np.array(a, dtype=np.float64)
    for _ in range(iterations):
        r = 0.5 * (r + np.linalg.inv(r).swapaxes(-1, -2))
    return r


def joint_dual_quaternions(skin: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(J,8) unit dual quaternions (real x y z w, dual x y z w) and (J,3,3) scale/shear matrices of the
    skinning matrices ``skin`` (J,3,4) or (J,4,4): ``M = [R | t] · S``."""
    a, t = skin[..., :3, :3], skin[..., :3, 3]
    r = polar(a)
    scale = r.swapaxes(-1, -2) @ a
    q = matrix_to_quat(r)
    pure_t = np.concatenate([t, np.zeros(t.shape[:-1] + (1,))], axis=-1)
    dual = 0.5 * quat_multiply(pure_t, q)
    return np.concatenate([q, dual], axis=-1), scale


def blend(dq: np.ndarray, joints: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Per vertex, ``Σ w_k s_k q̂_{j_k}`` normalised; ``joints``/``weights`` (V,K) heaviest first, so column 0
    is the reference joint of the antipodality check."""
    picked = dq[joints]  # (V,K,8)
    sign = np.where(np.sum(picked[..., :4] * picked[:, :1, :4], axis=-1) < 0, -1.0, 1.0)
    b = np.sum((weights * sign)[..., None] * picked, axis=1)
    return b / np.linalg.norm(b[:, :4], axis=1, keepdims=True)


def rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``q v q*`` for unit quaternions (x y z w) and vectors, row by row."""
    u, w = q[:, :3], q[:, 3:4]
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


def apply(b: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The rigid motion of unit dual quaternions ``b`` (V,8) applied to points ``v`` (V,3)."""
    real, dual = b[:, :4], b[:, 4:]
    conj = real * np.array([-1.0, -1.0, -1.0, 1.0])
    t = 2.0 * quat_multiply(dual, conj)[:, :3]
    return rotate(real, v) + t


def skin(positions: np.ndarray, normals: np.ndarray, joints: np.ndarray, weights: np.ndarray,
         matrices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Dual-quaternion skinned positions and normals of vertices with (V,K) ``joints``/``weights`` under the
    skinning matrices ``matrices`` (J,3,4) or (J,4,4)."""
    dq, scale = joint_dual_quaternions(matrices)
    b = blend(dq, joints, weights)
    scaled = np.einsum("vk,vkij,vj->vi", weights, scale[joints], positions)
    n = rotate(b[:, :4], normals)
    return apply(b, scaled), n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)


def hemisphere_signs(dq: np.ndarray) -> np.ndarray:
    """(J,J) float32 ``s[j, r]``: -1 where joint ``j``'s rotation is on the other side of the 4D sphere from joint
    ``r``'s (``q_j · q_r < 0``), else 1. ``s[j, r] q̂_j``, the same motion, is what a vertex whose heaviest joint is
    ``r`` blends."""
    real = dq[:, :4]
    return np.where(real @ real.T < 0, np.float32(-1.0), np.float32(1.0))


def joint_term(real_dual: np.ndarray, scale: np.ndarray, weights: np.ndarray, signed_weights: np.ndarray,
               out: np.ndarray, out_scale: np.ndarray, rigid: bool) -> None:
    """Joint ``j``'s dual-quaternion term for all its vertices (the tree path): ``w s q̂_j`` into ``out`` (R,8) and,
    unless ``rigid`` (no joint scales), ``w S_j`` into ``out_scale`` (R,12).

    ``real_dual`` (1,8) and ``scale`` (1,12) are the joint's rows of the pose; ``weights`` (R,1) its vertices'
    weights, ``signed_weights`` (R,1) the same times :func:`hemisphere_signs` for each vertex's heaviest joint.
    """
    np.dot(signed_weights, real_dual, out=out)
    if not rigid:
        np.dot(weights, scale, out=out_scale)
