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


def check_fit(positions: np.ndarray, matrix: sparse.spmatrix, skeleton: Skeleton, mesh_name: str = "the mesh") -> Fit:
    """The fit of the base pose of ``skeleton`` to ``positions`` (V,3) weighted by ``matrix`` (V,J skeleton order).

    Of the vertices a joint mostly moves (weight at least 0.5), the nearest should lie near one of its bones:
    within :data:`FIT_THRESHOLD` of the skeleton's size, or within the extent of those vertices (a thick limb).
    Never returns early: a skeleton of no size is itself the finding.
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
    children: dict[int, list[int]] = {}
    for j, p in enumerate(skeleton.parents):
        if p >= 0:
            children.setdefault(int(p), []).append(j)
    reach = FIT_THRESHOLD * size if size > 0 else FIT_THRESHOLD * mesh_size  # one joint: the mesh's scale
    misfits = []
    checked = 0
    for j in range(min(csc.shape[1], len(skeleton))):
        rows = csc.indices[csc.indptr[j]:csc.indptr[j + 1]]
        held = rows[csc.data[csc.indptr[j]:csc.indptr[j + 1]] >= 0.5]  # the vertices this joint mostly moves
        if not len(held):
            continue
        ends = [joints[c] for c in children.get(j, [])]
        if skeleton.parents[j] >= 0:
            parent = joints[skeleton.parents[j]]
            ends.append(parent)
            if j not in children:  # a leaf's bone is unknown: assume it goes on as far as its parent's
                ends.append(2 * joints[j] - parent)
        # the skin wraps its bones: in a bind pose some of a joint's vertices lie near one of them (a prop held away
        # from the hand still has the hand's own skin beside it)
        dist = float(_segments_distance(positions[held], joints[j], np.array(ends or [joints[j]])).min())
        extent = float(np.linalg.norm(np.ptp(positions[held], axis=0)))  # a thick limb's skin lies far out
        checked += 1
        if not dist <= max(reach, extent):  # a NaN distance is a misfit too
            misfits.append((dist, skeleton.names[j]))
    if len(skeleton) == 1:  # a single joint carries its mesh wherever it is
        fit.notes.append(f"bind-pose fit: one joint carries all of {mesh_name}")
        return fit
    if not misfits:
        fit.notes.append(f"bind-pose fit: all {checked} weighted joints lie within {FIT_THRESHOLD:.0%} of the "
                         "skeleton's size of their vertices")
        return fit
    misfits.sort(reverse=True)
    worst = listed([f"{name} {d:.1f}" for d, name in misfits], 5)
    finding = (f"the skeleton's base pose does not fit {mesh_name}: {len(misfits)} of {checked} weighted joints have "
               f"all their vertices more than {reach:.1f} units ({FIT_THRESHOLD:.0%} of the skeleton) and more than their "
               "own extent from their bones "
               f"(worst: {worst})")
    if len(misfits) > MISFIT_ERROR * checked:
        fit.error = f"{finding}: the mesh was bound in another pose; {WAY_OUT}"
    else:
        fit.warnings.append(f"{finding}; those parts may be drawn away from their bones")
    return fit


def require_fit(positions: np.ndarray, matrix: sparse.spmatrix, skeleton: Skeleton, source: str,
                mesh_name: str = "the mesh") -> None:
    """Refuse (one :class:`MismatchError` line naming ``source``, the skeleton's file) a base pose that cannot be
    the bind pose of the mesh."""
    fit = check_fit(positions, matrix, skeleton, mesh_name)
    if fit.error:
        raise MismatchError(f"{source}: {fit.error}")
