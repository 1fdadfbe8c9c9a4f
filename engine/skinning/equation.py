"""The skinning equation, ``v'_i = sum_j w_ji · T_j^W · (T_j^Bind)^-1 · v_i``, in one place.

:func:`joint_term` is one joint's term for all of its vertices at once (the lab's
``SkinnedGameObject::draw``); :class:`PaletteSkinner` evaluates the whole sum for every vertex in one
blend over all joint matrices (the path a game uses when it does not walk the tree).
"""

from __future__ import annotations

import numpy as np
from scipy import sparse


def skinning_matrices(world: np.ndarray, inverse_bind: np.ndarray) -> np.ndarray:
    """``T_j^W · (T_j^Bind)^-1`` for each joint: bind space to the joint's current world pose."""
    return world @ inverse_bind


# flat indices of a 3x3 matrix for its cofactors: cof[i, j] = m[i+1, j+1] m[i+2, j+2] - m[i+1, j+2] m[i+2, j+1]
_I1, _I2 = np.array([[((i + 1) % 3) * 3 + (j + 1) % 3 for j in range(3)] for i in range(3)]).ravel(), \
    np.array([[((i + 2) % 3) * 3 + (j + 2) % 3 for j in range(3)] for i in range(3)]).ravel()
_I3, _I4 = np.array([[((i + 1) % 3) * 3 + (j + 2) % 3 for j in range(3)] for i in range(3)]).ravel(), \
    np.array([[((i + 2) % 3) * 3 + (j + 1) % 3 for j in range(3)] for i in range(3)]).ravel()


def normal_matrix(skin: np.ndarray) -> np.ndarray:
    """The rotation that normals get: the inverse-transpose of the 3x3 part, with its scale taken out.

    The cofactor matrix is ``det · inverse-transpose``; dividing it by ``det^(2/3)`` leaves a pure
    rotation unchanged and removes a uniform scale.
    """
    m = np.ascontiguousarray(skin[..., :3, :3]).reshape(skin.shape[:-2] + (9,))
    cof = np.take(m, _I1, axis=-1) * np.take(m, _I2, axis=-1) - np.take(m, _I3, axis=-1) * np.take(m, _I4, axis=-1)
    det = np.sum(m[..., :3] * cof[..., :3], axis=-1)
    return (cof / (np.cbrt(det) ** 2)[..., None]).reshape(skin.shape[:-2] + (3, 3))


def weighted_points(weights: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """``w_ji · v_i`` as homogeneous rows ``(w x, w y, w z, w)``: the weight folded into the bind point once."""
    return np.column_stack([positions * weights[:, None], weights])


def joint_term(skin: np.ndarray, weighted_bind_points: np.ndarray) -> np.ndarray:
    """``w_ji · T_j^W · (T_j^Bind)^-1 · v_i`` for every vertex ``i`` of joint ``j``.

    ``skin`` is ``T_j^W · (T_j^Bind)^-1`` (4x4); the rows of ``weighted_bind_points`` are ``w_ji · v_i``
    in homogeneous form, so the term is one product: ``M · (w v) = w · (M · v)``.
    """
    return weighted_bind_points @ skin[:3, :].T


def joint_normal_term(normal_rotation: np.ndarray, weighted_bind_normals: np.ndarray) -> np.ndarray:
    """The same term for normals, ``w_ji · N_j · n_i``: rotation only, never translation or scale."""
    return weighted_bind_normals @ normal_rotation.T


def normalize_rows(v: np.ndarray) -> np.ndarray:
    """Unit rows (zero rows stay zero)."""
    length = np.sqrt(np.einsum("ij,ij->i", v, v))[:, None]
    return np.divide(v, length, out=np.zeros_like(v), where=length > 0)


class PaletteSkinner:
    """All joints at once: blend the per-vertex matrices ``sum_j w_ji M_j`` as one sparse product, then apply.

    ``vertex_weights`` (V,J) and ``corner_weights`` (G,J) are sparse; ``positions`` (V,3) and
    ``normals`` (G,3) are the bind pose. Vertices without weight follow ``rest`` (the character root).
    """

    def __init__(self, vertex_weights: sparse.csr_matrix, corner_weights: sparse.csr_matrix,
                 positions: np.ndarray, normals: np.ndarray, dtype=np.float32):
        self.dtype = dtype
        self.vertex_weights = vertex_weights.astype(dtype).tocsr()
        self.corner_weights = corner_weights.astype(dtype).tocsr()
        self.positions = np.ascontiguousarray(positions, dtype=dtype)
        self.points = np.column_stack([self.positions, np.ones(len(self.positions), dtype)])  # homogeneous v_i
        self.normals = np.ascontiguousarray(normals, dtype=dtype)
        self.rest_vertices = np.asarray(self.vertex_weights.sum(axis=1)).ravel() < 0.5
        self.rest_corners = np.asarray(self.corner_weights.sum(axis=1)).ravel() < 0.5

    def skin_positions(self, skin: np.ndarray, rest: np.ndarray | None = None) -> np.ndarray:
        """Skinned positions (V,3) for joint matrices ``skin`` (J,4,4)."""
        rows = np.ascontiguousarray(skin[:, :3, :], dtype=self.dtype).reshape(len(skin), 12)
        blended = (self.vertex_weights @ rows).reshape(-1, 3, 4)  # sum_j w_ji · M_j, per vertex
        out = np.einsum("vrc,vc->vr", blended, self.points)  # (sum_j w_ji M_j) · v_i
        if rest is not None and self.rest_vertices.any():
            p = self.positions[self.rest_vertices]
            out[self.rest_vertices] = p @ rest[:3, :3].T.astype(self.dtype) + rest[:3, 3]
        return out

    def skin_normals(self, skin: np.ndarray, rest: np.ndarray | None = None) -> np.ndarray:
        """Skinned unit normals (G,3), per GPU vertex."""
        rows = np.ascontiguousarray(normal_matrix(skin), dtype=self.dtype).reshape(len(skin), 9)
        blended = (self.corner_weights @ rows).reshape(-1, 3, 3)
        out = np.einsum("vrc,vc->vr", blended, self.normals)
        if rest is not None and self.rest_corners.any():
            out[self.rest_corners] = self.normals[self.rest_corners] @ normal_matrix(rest).T.astype(self.dtype)
        return normalize_rows(out)


def naive_skin(skin: np.ndarray, positions: np.ndarray, normals: np.ndarray, joint_index: np.ndarray,
               weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The lab's C++ loop transliterated: one vertex, one influence at a time. A benchmark baseline only."""
    out_p = np.zeros_like(positions)
    out_n = np.zeros_like(normals)
    for i in range(len(positions)):
        x, y, z = positions[i]
        nx, ny, nz = normals[i]
        acc = [0.0, 0.0, 0.0]
        nacc = [0.0, 0.0, 0.0]
        for k in range(joint_index.shape[1]):
            j = joint_index[i, k]
            if j < 0:
                continue
            w = weights[i, k]
            m = skin[j]
            for r in range(3):
                acc[r] += w * (m[r, 0] * x + m[r, 1] * y + m[r, 2] * z + m[r, 3])
                nacc[r] += w * (m[r, 0] * nx + m[r, 1] * ny + m[r, 2] * nz)
        length = (nacc[0] ** 2 + nacc[1] ** 2 + nacc[2] ** 2) ** 0.5 or 1.0
        out_p[i] = acc
        out_n[i] = [c / length for c in nacc]
    return out_p, out_n
