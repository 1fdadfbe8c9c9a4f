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

SUM_TOLERANCE = 0.0015  # Maya rounds to 3 decimals: sums of 0.999 to 1.001 are exact exports


@dataclass
class SkinBinding:
    """Weights attached to a mesh and a skeleton, normalised.

    ``matrix`` (V,J) sparse, rows summing to 1 (or 0 for an unweighted vertex).
    """

    matrix: sparse.csr_matrix
    unweighted: np.ndarray
    renormalised: int

    @classmethod
    def build(cls, mesh: OBJMesh, weights: SkinWeights, skeleton: Skeleton, warn: bool = True) -> SkinBinding:
        n = mesh.vertex_count
        if weights.max_index >= n:
            raise MismatchError(
                f"{weights.path or 'weights'}: a weight names vertex {weights.max_index}, but "
                f"{mesh.source or 'the mesh'} has only {n} 'v' lines")
        missing = [name for name in weights.joint_names if name not in skeleton]
        if missing:
            raise MismatchError(f"{weights.path or 'weights'}: joint {missing[0]!r} is not in the skeleton "
                                f"({len(missing)} such joints)")
        rows = np.concatenate([j.indices for j in weights.joints])
        cols = np.concatenate([np.full(len(j.indices), skeleton.index(j.name)) for j in weights.joints])
        vals = np.concatenate([j.weights for j in weights.joints])
        matrix = sparse.csr_matrix((vals, (rows, cols)), shape=(n, len(skeleton)))
        sums = np.asarray(matrix.sum(axis=1)).ravel()
        unweighted = sums <= 0
        off = (~unweighted) & (np.abs(sums - 1) > SUM_TOLERANCE)
        findings = ([f"{int(off.sum())} vertices have weights not summing to 1 (normalised)"] if off.any() else []) + (
            [f"{int(unweighted.sum())} vertices have no weight (they follow the character's root)"]
            if unweighted.any() else [])
        if warn and findings:
            warnings.warn(f"{weights.path or 'weights'}: {'; '.join(findings)}", stacklevel=2)
        scale = np.where(unweighted, 0.0, 1.0 / np.where(unweighted, 1.0, sums))
        matrix = sparse.diags(scale) @ matrix
        matrix = matrix.tocsr()
        matrix.eliminate_zeros()
        return cls(matrix, np.nonzero(unweighted)[0], int(off.sum()))

    def per_vertex(self) -> tuple[np.ndarray, np.ndarray]:
        """(V,K) joint indices (-1 padding) and weights, heaviest first."""
        coo = self.matrix.tocoo()
        return influence_table(coo.row.astype(np.int64), coo.col.astype(np.int64), coo.data, self.matrix.shape[0])
