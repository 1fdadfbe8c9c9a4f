"""``SkinData``: what every instance of one character shares (bind mesh, skeleton, clips, weights), laid out
once for the per-frame paths.

Skinning happens per GPU vertex (each distinct ``v/vt/vn`` corner), straight into the interleaved float32
array that is uploaded: position (3), normal (3), uv (2). ``v`` lines that no face uses get a GPU vertex
of their own past ``drawn`` so that every ``v`` is skinned (the posed OBJ keeps them), but no triangle
draws it.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
from scipy import sparse

from engine.animation.clip import AnimationClip, Skeleton
from engine.formats.morph_targets import MorphTargets
from engine.formats.obj import OBJMesh
from engine.formats.weights import SkinWeights, influence_table
from engine.skinning.binding import SkinBinding
from engine.skinning.dq_kernels import WORK_ROWS
from engine.skinning.kernels import BlendRuns, blend_runs, runs_pay
from engine.skinning.morphs import GpuMorphs, blend_pieces

VERTEX_FLOATS = 8  # position, normal, uv


@dataclass
class TreeLayout:
    """The lab's accumulator: one row per (GPU vertex, joint) pair, each joint's rows contiguous.

    Joint ``j`` (the last slot is the root, for vertices no joint moves) writes its terms into
    ``slices[j]`` from ``rows[j]``, its weighted bind data ``(w v, w, w n)`` (R,7); ``total`` (G, pairs)
    sums each GPU vertex's rows: the ``sum_j`` of the equation (``vertex`` (pairs,) is each row's GPU vertex, what
    the lab's own :func:`~engine.skinning.equation.sum_terms` is given). ``heaviest`` (pairs,) is each row's vertex's
    heaviest joint (dual quaternions are blended in its hemisphere).
    """

    slices: list[slice]
    rows: list[np.ndarray]
    total: sparse.csr_matrix
    pairs: int
    heaviest: np.ndarray
    vertex: np.ndarray


@dataclass
class SkinData:
    """What every instance of one character shares: the bind mesh, the skeleton, the clips, the weights, laid out
    per GPU vertex (made once by :meth:`build`; each :class:`SkinnedGameObject` instance keeps its own pose)."""

    mesh: OBJMesh
    skeleton: Skeleton
    clips: list[AnimationClip]
    binding: SkinBinding
    corner_v: np.ndarray
    drawn: int
    vertices: np.ndarray
    indices: np.ndarray
    joints: np.ndarray
    weights: np.ndarray
    tree: TreeLayout
    blend: np.ndarray  # (G,) float32: 0 linear blend .. 1 dual quaternion, per GPU vertex (the weights file's)
    morphs: GpuMorphs | None = None  # the mesh's morph targets on the GPU vertices, if it has any

    @classmethod
    def build(cls, mesh: OBJMesh, weights: SkinWeights, skeleton: Skeleton, clips: list[AnimationClip],
              bind: str = "auto", morphs: MorphTargets | None = None) -> SkinData:
        """The shared data; ``bind`` says how the weights meet the ``v`` lines (``auto``, ``index``, ``position``);
        ``morphs``: the mesh's morph targets (on its ``v`` lines), whose weight tracks the clips may carry."""
        mesh.ensure_normals()
        if morphs is not None:
            morphs.check(mesh.vertex_count, mesh.source, Path(mesh.source).stem if mesh.source is not None else "mesh")
        binding = SkinBinding.build(mesh, weights, skeleton, bind=bind)
        drawn = len(mesh.corners)
        unused = np.setdiff1d(np.arange(mesh.vertex_count), mesh.corner_v)
        corner_v = np.concatenate([mesh.corner_v, unused]).astype(np.int64)
        vertices = np.zeros((len(corner_v), VERTEX_FLOATS), np.float32)
        vertices[:, :3] = mesh.positions[corner_v]
        vertices[:drawn, 3:6] = mesh.normals[mesh.corners[:, 2]]
        if len(mesh.uvs):
            has_uv = mesh.corners[:, 1] >= 0
            vertices[:drawn, 6:8][has_uv] = mesh.uvs[mesh.corners[has_uv, 1]]
        # the weights per GPU vertex, with the root's slot (index J) for vertices no joint moves
        per_corner = binding.matrix[corner_v].tocsr()
        rest = np.asarray(per_corner.sum(axis=1)).ravel() <= 0
        rest_column = sparse.csr_matrix((np.ones(rest.sum()), (np.nonzero(rest)[0], np.zeros(rest.sum(), int))),
                                        shape=(len(corner_v), 1))
        with_rest = sparse.hstack([per_corner, rest_column]).tocsr()
        coo = with_rest.tocoo()
        joints, w = influence_table(coo.row.astype(np.int64), coo.col.astype(np.int64), coo.data, len(corner_v))
        blend = np.zeros(len(corner_v), np.float32)
        if weights.blend is not None:  # by the weights row each v line takes
            source = binding.match.source if binding.match is not None else np.arange(mesh.vertex_count)
            per_row = np.zeros(max(len(weights.blend), int(source.max(initial=-1)) + 1))
            per_row[: len(weights.blend)] = weights.blend
            blend[:] = np.where(source >= 0, per_row[np.maximum(source, 0)], 0.0)[corner_v]
        names = morphs.names if morphs is not None else []
        gpu_morphs = None if morphs is None else GpuMorphs.build(morphs, mesh.positions,
                                                                      mesh.corner_v[mesh.triangles], corner_v)
        return cls(mesh, skeleton, [c.reordered(skeleton.names).with_morphs(names) for c in clips], binding, corner_v,
                   drawn, vertices, mesh.triangles.astype(np.uint32).ravel(),
                   np.where(joints < 0, 0, joints).astype(np.int32), w.astype(np.float32),
                   _tree_layout(with_rest, vertices, joints), blend, gpu_morphs)

    @property
    def vertex_count(self) -> int:
        """GPU vertices, including the undrawn ones for unused ``v`` lines."""
        return len(self.corner_v)

    def top_influences(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """(G,k) float32 joint indices and weights per GPU vertex: the ``k`` heaviest, renormalised (the GPU
        path's attributes). Vertices no joint moves point at the root's slot (index J) with weight 1."""
        joints, weights = self.joints[:, :k], self.weights[:, :k]
        pad = k - joints.shape[1]
        joints, weights = np.pad(joints, ((0, 0), (0, pad))), np.pad(weights, ((0, 0), (0, pad)))
        return joints.astype(np.float32), (weights / weights.sum(axis=1, keepdims=True)).astype(np.float32)

    @property
    def bind_rows(self) -> np.ndarray:
        """(G,6) float32 bind position and normal per GPU vertex (a view of the vertex template)."""
        return self.vertices[:, :6]

    @cached_property
    def dq_work(self) -> np.ndarray:
        """Scratch rows for the dual-quaternion kernels, made when first used. Every call fills what it reads, so
        the instances on this data share one (a crowd does not hold one each)."""
        return np.zeros((WORK_ROWS, self.vertex_count), np.float32)

    @cached_property
    def bind_columns(self) -> np.ndarray:
        """(6,G) float32: the same by component (what the vectorised passes read)."""
        return np.ascontiguousarray(self.bind_rows.T)

    @cached_property
    def blend_runs(self) -> BlendRuns:
        """The palette blend's runs of vertices moved by the same joints (:func:`~engine.skinning.kernels.blend_runs`)."""
        return blend_runs(self.joints, self.weights)

    @cached_property
    def runs_pay(self) -> bool:
        """Whether the palette blend goes by runs on this mesh (:func:`~engine.skinning.kernels.runs_pay`)."""
        return runs_pay(self.blend_runs, self.vertex_count)

    @cached_property
    def no_morph_bytes(self) -> bytes:
        """The bytes of a pose's morph weights that are all zero (a quick test of "no shape applied")."""
        return bytes(4 * (len(self.morphs.targets) if self.morphs is not None else 0))  # (float32 weights)

    @cached_property
    def morph_pieces(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The morph shapes' deltas cut at the blend's runs (:func:`~engine.skinning.morphs.blend_pieces`), what the
        palette path's morphed blend reads."""
        return blend_pieces(self.morphs.kernel_layout, self.blend_runs.runs)


def _tree_layout(weights: sparse.csr_matrix, vertices: np.ndarray, joints: np.ndarray) -> TreeLayout:
    csc = weights.tocsc()
    csc.sort_indices()
    slices = [slice(int(a), int(b)) for a, b in zip(csc.indptr[:-1], csc.indptr[1:], strict=True)]
    rows = []
    for s in slices:
        g, w = csc.indices[s], csc.data[s].astype(np.float32)[:, None]
        rows.append(np.hstack([vertices[g, :3] * w, w, vertices[g, 3:6] * w]).astype(np.float32))
    pairs = len(csc.indices)
    total = sparse.csr_matrix((np.ones(pairs, np.float32), (csc.indices, np.arange(pairs))),
                              shape=(weights.shape[0], pairs))
    heaviest = np.where(joints[:, 0] < 0, weights.shape[1] - 1, joints[:, 0])
    return TreeLayout(slices, rows, total, pairs, heaviest[csc.indices], csc.indices.astype(np.int64))
