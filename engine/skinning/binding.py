"""Fit a weights file to a mesh and a skeleton: index checks, the weights policy, per-joint and per-vertex arrays."""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy import sparse

from engine.animation.clip import Skeleton
from engine.errors import MismatchError
from engine.formats.obj import OBJMesh
from engine.formats.weights import SkinWeights, influence_table
from engine.skinning.vertex_match import VertexMatch, match_vertices

SUM_TOLERANCE = 0.0015  # Maya rounds to 3 decimals: sums of 0.999 to 1.001 are exact exports


@dataclass
class SkinBinding:
    """Weights attached to a mesh and a skeleton, normalised.

    ``matrix`` (V,J) sparse, rows summing to 1 (or 0 for an unweighted vertex).
    """

    matrix: sparse.csr_matrix
    unweighted: np.ndarray
    renormalised: int
    match: VertexMatch | None = None

    @classmethod
    def build(cls, mesh: OBJMesh, weights: SkinWeights, skeleton: Skeleton, warn: bool = True,
              bind: str = "auto") -> SkinBinding:
        """The weights on ``mesh``'s ``v`` lines, matched as ``bind`` says (:func:`match_vertices`)."""
        n = mesh.vertex_count
        missing = [name for name in weights.joint_names if name not in skeleton]
        if missing:
            raise MismatchError(f"{weights.path or 'weights'}: joint {missing[0]!r} is not in the skeleton "
                                f"({len(missing)} such joints)")
        table = weight_table(weights, [skeleton.index(name) for name in weights.joint_names], len(skeleton))
        match = match_vertices(mesh.positions, weighted_rows(table), weights.points, bind,
                               str(weights.path or "weights"), mesh.source or "the mesh")
        if match.mode == "index" and weights.max_index >= n:
            raise MismatchError(
                f"{weights.path or 'weights'}: a weight names vertex {weights.max_index}, but "
                f"{mesh.source or 'the mesh'} has only {n} 'v' lines")
        matrix = rows_of(table, match.source)
        sums = np.asarray(matrix.sum(axis=1)).ravel()
        unweighted = sums <= 0
        off = (~unweighted) & (np.abs(sums - 1) > SUM_TOLERANCE)
        findings = [f for f in match.findings() if "have no weight" not in f]
        findings += [f"{int(off.sum())} vertices have weights not summing to 1 (normalised)"] if off.any() else []
        findings += ([f"{int(unweighted.sum())} vertices have no weight (they follow the character's root)"]
                     if unweighted.any() else [])
        if warn and findings:
            warnings.warn(f"{weights.path or 'weights'}: {'; '.join(findings)}", stacklevel=2)
        scale = np.where(unweighted, 0.0, 1.0 / np.where(unweighted, 1.0, sums))
        matrix = sparse.diags(scale) @ matrix
        matrix = matrix.tocsr()
        matrix.eliminate_zeros()
        return cls(matrix, np.nonzero(unweighted)[0], int(off.sum()), match)

    def per_vertex(self) -> tuple[np.ndarray, np.ndarray]:
        """(V,K) joint indices (-1 padding) and weights, heaviest first."""
        coo = self.matrix.tocoo()
        return influence_table(coo.row.astype(np.int64), coo.col.astype(np.int64), coo.data, self.matrix.shape[0])


def weight_table(weights: SkinWeights, columns: list[int], width: int) -> sparse.csr_matrix:
    """The weights file as a sparse (rows, ``width``) table: row = the file's vertex index, column ``columns[k]``
    for its k-th ``<weights>`` element (a joint named twice adds up)."""
    rows = np.concatenate([j.indices for j in weights.joints] or [np.zeros(0, np.int64)])
    cols = np.concatenate([np.full(len(j.indices), c) for j, c in zip(weights.joints, columns, strict=True)]
                          or [np.zeros(0, np.int64)])
    vals = np.concatenate([j.weights for j in weights.joints] or [np.zeros(0)])
    size = max(weights.vertex_count(), 1)
    return sparse.csr_matrix((vals, (rows, cols)), shape=(size, width))


def weighted_rows(table: sparse.csr_matrix) -> np.ndarray:
    """The rows of a weight table whose weights sum above 0, sorted."""
    return np.nonzero(np.asarray(table.sum(axis=1)).ravel() > 0)[0]


def rows_of(table: sparse.csr_matrix, source: np.ndarray) -> sparse.csr_matrix:
    """One row per ``v`` line: the table's row ``source[i]``, or zeros where it is -1."""
    picked = table[np.maximum(source, 0)].tocsr()
    return (sparse.diags((source >= 0).astype(np.float64)) @ picked).tocsr()
