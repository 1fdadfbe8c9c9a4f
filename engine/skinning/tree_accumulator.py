"""The lab's intermediate mesh for one character: the joints' terms of the skinning equation, then the root's sum.

Once per frame the root makes every joint's term matrix at once (:func:`term_matrices`; with dual quaternions,
every (vertex, joint) pair's weight signed for the hemisphere of the vertex's heaviest joint). Then, as the lab's
recursion visits each joint, :meth:`TreeAccumulator.add` writes that joint's ``w_ji · T_j^W · (T_j^Bind)^-1 · v_i``
for all of its vertices into its slice (one product), and :meth:`TreeAccumulator.finish` sums each vertex's terms
(``sum_j``), renormalises the normals and writes the interleaved vertex array. The linear blend here is plain
numpy, the reference the compiled palette path is tested against; the dual quaternions' per-vertex normalisation
is compiled (numpy costs 4-5x the linear blend there).
"""

from __future__ import annotations

import numpy as np

from engine.animation.pose import Pose
from engine.skinning import dual_quaternion
from engine.skinning.dq_kernels import apply_dual_quaternions
from engine.skinning.equation import joint_term, normalize_rows, sum_terms
from engine.skinning.skin_data import SkinData


def term_matrices(skin: np.ndarray, normal_rotation: np.ndarray, out: np.ndarray) -> np.ndarray:
    """Every joint's matrix of :func:`~engine.skinning.equation.joint_term` at once, ``[[M^T, 0], [0, N^T]]`` (J,7,6),
    from the (J,3,4) skinning matrices and (J,3,3) normal rotations: a weighted row ``(w v, w, w n)`` times it is
    the joint's term ``(w M v, w N n)``."""
    out[:, :4, :3] = skin.swapaxes(-1, -2)
    out[:, 4:, 3:] = normal_rotation.swapaxes(-1, -2)
    return out


class TreeAccumulator:
    """One character's accumulator (instances on shared :class:`SkinData` each have their own), over its pose."""

    def __init__(self, data: SkinData, pose: Pose):
        tree = self.tree = data.tree
        self.data, self.pose = data, pose
        slots = len(tree.rows)  # the joints, then the root's slot (for vertices no joint moves)
        self.terms = np.zeros((tree.pairs, 6), np.float32)
        self.matrices = np.zeros((slots, 7, 6), np.float32)
        # per slot: (its weighted bind rows, its term matrix, its slice of the accumulator), views made once
        self.linear = [(rows, self.matrices[j], self.terms[s]) if len(rows) else None
                       for j, (rows, s) in enumerate(zip(tree.rows, tree.slices, strict=True))]
        self.dual: list | None = None  # the same for dual quaternions, made when first used
        self.rigid = True
        self.morphed: np.ndarray | None = None  # (pairs,7) this character's weighted rows of its morphed bind mesh
        self.bind_columns = data.bind_columns  # what the dual quaternions apply to: the bind mesh, or the morphed one

    def use_bind(self, rows: np.ndarray | None) -> None:
        """The joints' terms from these (G,6) bind positions and normals (a morphed bind mesh, ``v_i + sum_k m_k
        Δ_ki``), or from the bind mesh itself again (None). Each joint's weighted rows ``(w v, w, w n)`` are made
        from them, in plain numpy."""
        tree = self.tree
        if rows is None:
            if self.morphed is not None:
                self.linear = [None if v is None else (base, v[1], v[2])
                               for v, base in zip(self.linear, tree.rows, strict=True)]
                self.morphed, self.bind_columns = None, self.data.bind_columns
            return
        if self.morphed is None:
            self.morphed = np.concatenate(tree.rows) if tree.rows else np.zeros((0, 7), np.float32)
            self.linear = [None if v is None else (self.morphed[s], v[1], v[2])
                           for v, s in zip(self.linear, tree.slices, strict=True)]
        w = self.morphed[:, 3:4]
        np.multiply(rows[tree.vertex, :3], w, out=self.morphed[:, :3])
        np.multiply(rows[tree.vertex, 3:6], w, out=self.morphed[:, 4:7])
        self.bind_columns = np.ascontiguousarray(rows.T)

    def _dual_views(self) -> list:
        """Per slot: its dual quaternion and scale rows (views of the pose), its weights and signed weights, and its
        slices of the two accumulators."""
        tree, pose = self.tree, self.pose
        slots = len(tree.rows)
        self.dq_terms = np.zeros((tree.pairs, 8), np.float32)
        self.scale_terms = np.zeros((tree.pairs, 12), np.float32)
        self.weights = np.concatenate([rows[:, 3] for rows in tree.rows])[:, None]  # w_ji, pair by pair
        self.signed_weights = np.zeros_like(self.weights)
        slot_of_pair = np.repeat(np.arange(slots), [len(rows) for rows in tree.rows])
        self.sign_index = slot_of_pair * slots + tree.heaviest  # where each pair's sign is in hemisphere_signs
        self.signs = np.zeros(tree.pairs, np.float32)
        return [(pose.dq[j:j + 1], pose.dq_scale[j:j + 1], self.weights[s], self.signed_weights[s], self.dq_terms[s],
                 self.scale_terms[s]) if len(rows) else None for j, (rows, s) in enumerate(zip(tree.rows, tree.slices,
                                                                                               strict=True))]

    def prepare(self, method: str) -> None:
        """Once per frame, before the joints add their terms: every joint's term matrix (linear), or every pair's
        weight signed for the hemisphere of its vertex's heaviest joint (dual quaternions, computed by the pose)."""
        pose = self.pose
        if method != "dq":
            term_matrices(pose.skin.reshape(-1, 3, 4), pose.normal.reshape(-1, 3, 4)[..., :3], self.matrices)
        if method != "linear":
            if self.dual is None:
                self.dual = self._dual_views()
            np.take(dual_quaternion.hemisphere_signs(pose.dq).ravel(), self.sign_index, out=self.signs)
            np.multiply(self.weights[:, 0], self.signs, out=self.signed_weights[:, 0])
            self.rigid = pose.dq_rigid

    def add(self, slot: int, method: str) -> None:
        """Joint ``slot``'s terms for all of its vertices: ``w_ji · M_j · v_i`` and ``w_ji · N_j · n_i`` as one
        product of its weighted rows ``(w v, w, w n)`` and its term matrix; with dual quaternions ``w_ji · q̂_j``."""
        if method != "dq":
            views = self.linear[slot]
            if views is not None:
                np.dot(views[0], views[1], out=views[2])
        if method != "linear":
            views = self.dual[slot]
            if views is not None:
                dual_quaternion.joint_term(*views, self.rigid)

    def add_lab(self, slot: int, skin: np.ndarray, normal_rotation: np.ndarray) -> None:
        """The same linear term through the lab's own :func:`~engine.skinning.equation.joint_term` (a handout's
        student code, one joint at a time)."""
        views = self.linear[slot]
        if views is not None:
            joint_term(skin, normal_rotation, views[0], views[2])

    def finish(self, method: str, vertices: np.ndarray, work: np.ndarray | None = None, lab: bool = False) -> None:
        """The root's sum of the joints' terms per vertex (``sum_j``), into the vertex array's first six columns
        (``lab``: by the lab's own :func:`~engine.skinning.equation.sum_terms`, a handout's student code).
        Dual quaternions (``work``: the kernels' scratch rows) are then normalised and applied per vertex by the
        compiled step the palette path shares, which also blends them with the linear result by the weights'
        blendWeights."""
        total = self.tree.total
        if method != "dq":
            # v'_i = sum_j of the joints' terms (positions, then normals)
            linear = sum_terms(self.terms, self.tree.vertex, len(vertices)) if lab else total @ self.terms
            normals = linear[:, 3:]
            normalize_rows(normals, out=normals)
            vertices[:, :6] = linear
        if method != "linear":
            scale = self.scale_terms[:1] if self.rigid else total @ self.scale_terms  # (no scale: not summed)
            apply_dual_quaternions(total @ self.dq_terms, scale, self.rigid, self.bind_columns, self.data.blend,
                                   method == "blend", work, vertices)
