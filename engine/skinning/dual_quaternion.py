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
dual quaternions). The compiled per-vertex form is :func:`engine.skinning.kernels.dual_quaternion_blend`.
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


def joint_term(dq: np.ndarray, scale: np.ndarray, j: int, reference: np.ndarray, weights: np.ndarray,
               out: np.ndarray) -> None:
    """Joint ``j``'s dual-quaternion term for all its vertices (the tree path): ``w s q̂_j`` (8), ``w S_j`` (9).

    ``dq``/``scale`` are the pose's (J+1,8)/(J+1,9) tables, ``reference`` each vertex's heaviest joint,
    ``weights`` its weight for ``j``: ``s`` = ±1 puts ``q_j`` in the reference's hemisphere.
    """
    flip = (dq[:, :4] @ dq[j, :4]) < 0  # for each possible reference joint, is q_j on the other side?
    signed = np.where(flip[reference], -weights, weights)
    np.multiply(signed[:, None], dq[j], out=out[:, :8])
    np.multiply(weights[:, None], scale[j], out=out[:, 8:])


def finish(accumulated: np.ndarray, bind: np.ndarray, out: np.ndarray) -> None:
    """The root's step of the tree path: each vertex's summed terms (G,17) normalised and applied to its bind
    position and normal (G,6), into ``out`` (G,6). Column by column (float32), the formulas of :func:`apply`."""
    a = np.ascontiguousarray(accumulated.T)  # (17,G): a[0:4] the real part, a[4:8] the dual, a[8:17] the scale
    length = np.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2] + a[3] * a[3])
    rx, ry, rz, rw, dx, dy, dz, dw = (a[k] / length for k in range(8))
    px, py, pz = bind[:, 0], bind[:, 1], bind[:, 2]
    scaled = (a[8] * px + a[9] * py + a[10] * pz, a[11] * px + a[12] * py + a[13] * pz,
              a[14] * px + a[15] * py + a[16] * pz)  # phase 1: the blended scale/shear
    t = (2 * (rw * dx - dw * rx + ry * dz - rz * dy), 2 * (rw * dy - dw * ry + rz * dx - rx * dz),
         2 * (rw * dz - dw * rz + rx * dy - ry * dx))
    for first, (x, y, z) in ((0, scaled), (3, (bind[:, 3], bind[:, 4], bind[:, 5]))):  # rotate points, normals
        cx, cy, cz = ry * z - rz * y + rw * x, rz * x - rx * z + rw * y, rx * y - ry * x + rw * z
        out[:, first] = x + 2 * (ry * cz - rz * cy)
        out[:, first + 1] = y + 2 * (rz * cx - rx * cz)
        out[:, first + 2] = z + 2 * (rx * cy - ry * cx)
    out[:, 0] += t[0]
    out[:, 1] += t[1]
    out[:, 2] += t[2]
    n = out[:, 3:6]
    n /= np.maximum(np.sqrt(np.sum(n * n, axis=1)), 1e-12)[:, None]
