"""The skinning equation, ``v'_i = sum_j w_ji · T_j^W · (T_j^Bind)^-1 · v_i``, in one place.

:func:`joint_term` is one joint's term for all of its vertices at once (the lab's
``SkinnedGameObject::draw``), in plain numpy: the course's reference. The regions between
``# lab-solution`` comments are what the skinning lab's handout (``python -m engine handout skinning``)
asks students to write. The palette path evaluates the
whole sum for every vertex at once in the compiled :func:`engine.skinning.kernels.linear_blend`.
"""

from __future__ import annotations

import numpy as np


def skinning_matrices(world: np.ndarray, inverse_bind: np.ndarray) -> np.ndarray:
    """``T_j^W · (T_j^Bind)^-1`` for each joint: bind space to the joint's current world pose."""
    return world @ inverse_bind


def skinning_matrix(world: np.ndarray, bind: np.ndarray) -> np.ndarray:
    """One joint's ``T_j^W · (T_j^Bind)^-1`` (4x4, column vectors) from its world and bind matrices.

    The lab inverts the bind matrix once at load; this is the formula as the lab writes it.
    """
    # lab-solution: begin skinning/skinning_matrix
    return world @ np.linalg.inv(bind)
    # lab-solution: end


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
    # lab-solution: begin skinning/normal_matrix
    m = np.ascontiguousarray(skin[..., :3, :3]).reshape(skin.shape[:-2] + (9,))
    cof = np.take(m, _I1, axis=-1) * np.take(m, _I2, axis=-1) - np.take(m, _I3, axis=-1) * np.take(m, _I4, axis=-1)
    det = np.sum(m[..., :3] * cof[..., :3], axis=-1)
    return (cof / (np.cbrt(det) ** 2)[..., None]).reshape(skin.shape[:-2] + (3, 3))
    # lab-solution: end


def joint_term(skin: np.ndarray, normal_rotation: np.ndarray, weighted_rows: np.ndarray, out: np.ndarray) -> None:
    """``w_ji · T_j^W · (T_j^Bind)^-1 · v_i`` and ``w_ji · N_j · n_i`` for every vertex ``i`` of joint ``j``.

    ``skin`` is ``T_j^W · (T_j^Bind)^-1`` (its top 3x4), ``normal_rotation`` its rotation for normals
    (never translation or scale); each row of ``weighted_rows`` is ``(w_ji v_i, w_ji, w_ji n_i)``, the
    weight folded into the bind data once, so the term is one product: ``M · (w v) = w · (M · v)``.
    ``out`` gets the positions in columns 0-2 and the normals in 3-5.
    """
    # lab-solution: begin skinning/joint_term
    both = np.zeros((7, 6), dtype=out.dtype)  # [[M^T, 0], [0, N^T]]: positions and normals in one product
    both[:4, :3] = skin.T
    both[4:, 3:] = normal_rotation.T
    np.matmul(weighted_rows, both, out=out)
    # lab-solution: end


def sum_terms(terms: np.ndarray, vertex_of_term: np.ndarray, vertex_count: int) -> np.ndarray:
    """The root's ``sum_j``: each vertex's position and normal, the sum of the terms of the joints that move it.

    Row ``k`` of ``terms`` (K,6) is one joint's term for vertex ``vertex_of_term[k]``; a vertex appears once per
    joint that moves it, and a vertex no term names stays zero. Returns (vertex_count, 6).
    """
    # lab-solution: begin skinning/sum_terms
    out = np.zeros((vertex_count, terms.shape[1]), dtype=terms.dtype)
    np.add.at(out, vertex_of_term, terms)
    return out
    # lab-solution: end


def normalize_rows(v: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Unit rows of an (N,3) array (zero rows stay zero), into ``out`` if given (which may be ``v`` itself)."""
    # lab-solution: begin skinning/normalize_rows
    if out is None:
        out = v.copy()
    elif out is not v:
        out[...] = v
    x, y, z = out[:, 0], out[:, 1], out[:, 2]  # column by column, in place: faster than sums over rows of 3
    inverse = x * x
    inverse += y * y
    inverse += z * z
    np.sqrt(inverse, out=inverse)
    np.maximum(inverse, 1e-30, out=inverse)  # zero rows stay zero
    np.divide(1.0, inverse, out=inverse)
    x *= inverse
    y *= inverse
    z *= inverse
    return out
    # lab-solution: end
