"""Can a skeleton's base pose be the bind pose of a mesh? The check ``validate``, ``load`` and the tools share.

A base pose cannot be a bind pose when its joints stand on one point (an exporter that writes every
``[BasePosition]`` translation as 0 and puts the offsets into the frames), or when most weighted joints lie
far from the vertices they move (the mesh was bound in another pose). Then skinning stretches the mesh
apart, so it is refused, with the way out: ``--bind-pose FILE``, the bind skeleton from another file.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import sparse

from engine.animation.clip import Skeleton
from engine.errors import MismatchError, listed

FIT_THRESHOLD = 0.12  # a joint's vertices may lie this share of the skeleton's size away from its bones
MISFIT_ERROR = 0.25   # more than this share of the weighted joints misfitting: not this mesh's bind pose
WAY_OUT = "give the mesh's bind pose with --bind-pose FILE (an HTR, FBX or glTF of the same rig)"


@dataclass
class Fit:
    """What the check found: at most one ``error`` (refuse), ``warnings`` (draw, but look), ``notes``."""

    error: str | None = None
    warnings: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


def _segments_distance(points: np.ndarray, a: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """(P,) distance of each point to the nearest of the segments from ``a`` to each of ``ends`` (E,3)."""
    ab = ends - a  # (E,3)
    denom = np.einsum("ij,ij->i", ab, ab)
    t = np.einsum("pj,ej->pe", points - a, ab) / np.where(denom > 0, denom, 1.0)
    t = np.clip(np.where(denom > 0, t, 0.0), 0.0, 1.0)
    nearest = a + t[..., None] * ab[None]  # (P,E,3)
    return np.linalg.norm(points[:, None] - nearest, axis=2).min(axis=1)


FAR_WEIGHT = 0.25  # a vertex weighted to a joint whose bones are this share of the skeleton farther than its nearest
FAR_SHARE = 0.1    # bone, by a weight of this or more, is a painting slip (a finger moved by the head)


def _joint_bones(skeleton: Skeleton) -> list[np.ndarray]:
    """Each joint's bone ends (E,3): to its children, to its parent, and a leaf's (whose bone is unknown) running on
    as far as its parent's."""
    joints = skeleton.bind_world[:, :3, 3]
    children: dict[int, list[int]] = {}
    for j, p in enumerate(skeleton.parents):
        if p >= 0:
            children.setdefault(int(p), []).append(j)
    bones = []
    for j in range(len(skeleton)):
        ends = [joints[c] for c in children.get(j, [])]
        if skeleton.parents[j] >= 0:
            parent = joints[skeleton.parents[j]]
            ends.append(parent)
            if j not in children:
                ends.append(2 * joints[j] - parent)
        bones.append(np.array(ends or [joints[j]]))
    return bones


@dataclass
class FarWeight:
    """A vertex moved by a joint far from it, where another joint's bone passes near (distances in the mesh's units)."""

    vertex: int
    joint: str
    weight: float
    distance: float
    nearest: str
    nearest_distance: float


def far_weights(positions: np.ndarray, matrix: sparse.spmatrix, skeleton: Skeleton) -> list[FarWeight]:
    """Vertices weighted :data:`FAR_SHARE` or more to a joint whose bones lie :data:`FAR_WEIGHT` of the skeleton's
    size farther from them than the nearest bone does (a finger moved by the head, a foot by a hand), farthest
    first."""
    joints = skeleton.bind_world[:, :3, 3]
    size = float(np.ptp(joints, axis=0).max()) if len(joints) > 1 else 0.0
    csr = sparse.csr_matrix(matrix)[:, : len(skeleton)].tocoo()
    keep = csr.data >= FAR_SHARE
    rows, cols, shares = csr.row[keep], csr.col[keep], csr.data[keep]
    if not size > 0 or not len(rows):
        return []
    points = np.asarray(positions, float)
    moved = np.unique(rows)
    distance = np.full((len(points), len(skeleton)), np.inf)
    bones = _joint_bones(skeleton)
    for j in np.unique(cols):  # (the nearest of the joints that move anything: a hand's, not its end site's)
        distance[moved, j] = _segments_distance(points[moved], joints[j], bones[j])
    own = distance[rows, cols]
    nearest = distance[rows].argmin(axis=1)
    gap = own - distance[rows, nearest]
    far = np.flatnonzero(gap > FAR_WEIGHT * size)
    far = far[np.argsort(-gap[far])]
    names = skeleton.names
    return [FarWeight(int(rows[k]), names[cols[k]], float(shares[k]), float(own[k]), names[nearest[k]],
                      float(distance[rows[k], nearest[k]])) for k in far]


def check_fit(positions: np.ndarray, matrix: sparse.spmatrix, skeleton: Skeleton, mesh_name: str = "the mesh",
              far: bool = True) -> Fit:
    """The fit of the base pose of ``skeleton`` to ``positions`` (V,3) weighted by ``matrix`` (V,J skeleton order).

    Of the vertices a joint mostly moves (weight at least 0.5), the nearest should lie near one of its bones:
    within :data:`FIT_THRESHOLD` of the skeleton's size, or within the extent of those vertices (a thick limb).
    With ``far``, a fitting pose is also searched for vertices weighted to a joint far from them (:func:`far_weights`).
    """
    fit = Fit()
    joints = skeleton.bind_world[:, :3, 3]
    size = float(np.ptp(joints, axis=0).max()) if len(joints) else 0.0
    if len(skeleton) > 1 and not size > 0:
        fit.error = (f"the skeleton's base pose has no size: all {len(skeleton)} joints stand on one point (every "
                     f"[BasePosition] translation is 0?), so it cannot be the bind pose of {mesh_name}; {WAY_OUT}")
        return fit
    mesh_size = float(np.ptp(positions, axis=0).max()) if len(positions) else 0.0
    if size > 0 and mesh_size > 0 and not 0.25 < mesh_size / size < 4.0:
        fit.warnings.append(f"{mesh_name} is {mesh_size:.4g} units across but the skeleton {size:.4g}: "
                            "different units (cm vs mm vs m)?")
    csc = sparse.csc_matrix(matrix)
    csc.sort_indices()
    bones = _joint_bones(skeleton)
    reach = FIT_THRESHOLD * size if size > 0 else FIT_THRESHOLD * mesh_size  # one joint: the mesh's scale
    misfits = []
    checked = 0
    for j in range(min(csc.shape[1], len(skeleton))):
        rows = csc.indices[csc.indptr[j]:csc.indptr[j + 1]]
        held = rows[csc.data[csc.indptr[j]:csc.indptr[j + 1]] >= 0.5]  # the vertices this joint mostly moves
        if not len(held):
            continue
        # the skin wraps its bones: in a bind pose some of a joint's vertices lie near one of them (a prop held away
        # from the hand still has the hand's own skin beside it)
        dist = float(_segments_distance(positions[held], joints[j], bones[j]).min())
        extent = float(np.linalg.norm(np.ptp(positions[held], axis=0)))  # a thick limb's skin lies far out
        checked += 1
        if not dist <= max(reach, extent):  # a NaN distance is a misfit too
            misfits.append((dist, skeleton.names[j]))
    if len(skeleton) == 1:  # a single joint carries its mesh wherever it is
        fit.notes.append(f"bind-pose fit: one joint carries all of {mesh_name}")
        return fit
    if misfits:
        misfits.sort(reverse=True)
        worst = listed([f"{name} {d:.1f}" for d, name in misfits], 5)
        finding = (f"the skeleton's base pose does not fit {mesh_name}: {len(misfits)} of {checked} weighted joints "
                   f"have all their vertices more than {reach:.1f} units ({FIT_THRESHOLD:.0%} of the skeleton) and more "
                   f"than their own extent from their bones (worst: {worst})")
        if len(misfits) > MISFIT_ERROR * checked:
            fit.error = f"{finding}: the mesh was bound in another pose; {WAY_OUT}"
            return fit
        fit.warnings.append(f"{finding}; those parts may be drawn away from their bones")
    else:
        fit.notes.append(f"bind-pose fit: all {checked} weighted joints lie within {FIT_THRESHOLD:.0%} of the "
                         "skeleton's size of their vertices")
    slips = far_weights(positions, matrix, skeleton) if far else []
    if slips:
        f = slips[0]
        also = f"; also v {listed([str(g.vertex + 1) for g in slips[1:]], 5)}" if len(slips) > 1 else ""
        fit.warnings.append(
            f"{len(slips)} weights move a vertex by a joint far from it, where another's bone passes near (a painting "
            f"slip?): v {f.vertex + 1} at ({', '.join(f'{c:.4g}' for c in positions[f.vertex])}) is weighted "
            f"{f.weight:.2f} to {f.joint}, {f.distance:.4g} units from its bones, where {f.nearest}'s passes "
            f"{f.nearest_distance:.3g} away{also}")
    return fit


def require_fit(positions: np.ndarray, matrix: sparse.spmatrix, skeleton: Skeleton, source: str,
                mesh_name: str = "the mesh") -> None:
    """Refuse (one :class:`MismatchError` line naming ``source``, the skeleton's file) a base pose that cannot be
    the bind pose of the mesh."""
    fit = check_fit(positions, matrix, skeleton, mesh_name, far=False)
    if fit.error:
        raise MismatchError(f"{source}: {fit.error}")
