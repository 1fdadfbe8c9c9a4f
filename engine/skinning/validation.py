"""Do a mesh, a weights file and an HTR skeleton fit together? A report of errors and warnings."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from engine.animation.clip import Skeleton
from engine.formats.weights import SkinWeights
from engine.skinning.binding import SUM_TOLERANCE

FIT_THRESHOLD = 0.12  # a joint's vertices may lie this share of the skeleton's size away from its bones


@dataclass
class Report:
    """Findings of :func:`validate`: ``errors`` stop skinning, ``warnings`` make it look wrong, ``notes`` inform."""

    errors: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.errors

    def text(self) -> str:
        lines = [f"ERROR   {m}" for m in self.errors] + [f"WARNING {m}" for m in self.warnings]
        lines += [f"note    {m}" for m in self.notes]
        verdict = "FAIL" if self.errors else ("PASS with warnings" if self.warnings else "PASS")
        return "\n".join(lines + [f"{verdict}: {len(self.errors)} errors, {len(self.warnings)} warnings"])


def listed(names: list[str], limit: int = 8) -> str:
    """The first ``limit`` names, with "…" (and how many more) when there are more."""
    more = len(names) - limit
    return ", ".join(names[:limit]) + (f", … ({more} more)" if more > 0 else "")


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    ab = b - a
    denom = float(ab @ ab)
    t = 0.0 if denom == 0 else float(np.clip((p - a) @ ab / denom, 0.0, 1.0))
    return float(np.linalg.norm(p - (a + t * ab)))


def validate(positions: np.ndarray, weights: SkinWeights, skeleton: Skeleton, mesh_name: str = "mesh") -> Report:
    """Check vertex counts and indices, joint names, weight sums, unweighted vertices and the bind-pose fit."""
    r = Report()
    n = len(positions)
    r.notes.append(f"{mesh_name}: {n} vertices; weights: {len(weights.joints)} joints; "
                   f"skeleton: {len(skeleton)} joints")
    if weights.max_index >= n:
        r.errors.append(f"the weights name vertex {weights.max_index} but {mesh_name} has only {n} vertices")
    if len(weights.points) and len(weights.points) != n:
        r.warnings.append(f"the weights' shape has {len(weights.points)} points but {mesh_name} has {n} vertices: "
                          "were they exported from the same mesh?")
    elif len(weights.points) == n and n:
        gap = float(np.linalg.norm(weights.points - positions, axis=1).max())
        if gap > 1e-3 * max(float(np.ptp(positions, axis=0).max()), 1e-9):
            r.warnings.append(f"the weights' shape points differ from {mesh_name}'s vertices by up to {gap:.3g} "
                              "(different mesh, or vertices in another order?)")
    unknown = [j for j in weights.joint_names if j not in skeleton]
    if unknown:
        r.errors.append(f"{len(unknown)} joints of the weights are not in the skeleton: {listed(unknown)}")
    unused = [j for j in skeleton.names if j not in set(weights.joint_names)]
    if unused:
        r.notes.append(f"{len(unused)} skeleton joints have no weights element: {listed(unused)}")
    sums = weights.sums(n)
    off = (sums > 0) & (np.abs(sums - 1) > SUM_TOLERANCE)
    if off.any():
        lo, hi = sums[off].min(), sums[off].max()
        r.warnings.append(f"{int(off.sum())} vertices have weights summing to {lo:.3f}..{hi:.3f}, not 1 "
                          "(they will be normalised)")
    if (sums <= 0).any():
        r.warnings.append(f"{int((sums <= 0).sum())} vertices have no weight (they follow the character's root)")
    counts = weights.influence_counts(n)
    r.notes.append(f"influences per vertex: at most {int(counts.max()) if n else 0}; weight sums "
                   f"{sums.min() if n else 0:.3f}..{sums.max() if n else 0:.3f}")
    if not (np.isfinite(skeleton.bind_world).all() and np.isfinite(positions).all()):
        r.errors.append("the bind pose or the mesh holds numbers too large to compute with (not finite)")
    if not r.errors:
        _check_fit(r, positions, weights, skeleton, mesh_name)
    return r


def _check_fit(r: Report, positions: np.ndarray, weights: SkinWeights, skeleton: Skeleton, mesh_name: str) -> None:
    """Each joint's weighted vertex centroid should lie near one of its bones in the bind pose."""
    joints = skeleton.bind_world[:, :3, 3]
    size = float(np.ptp(joints, axis=0).max())
    mesh_size = float(np.ptp(positions, axis=0).max()) if len(positions) else 0.0
    if size <= 0 or mesh_size <= 0:
        return
    ratio = mesh_size / size
    if not 0.25 < ratio < 4.0:
        r.warnings.append(f"{mesh_name} is {mesh_size:.4g} units across but the skeleton {size:.4g}: "
                          "different units (cm vs mm vs m)?")
    children: dict[int, list[int]] = {}
    for j, p in enumerate(skeleton.parents):
        if p >= 0:
            children.setdefault(int(p), []).append(j)
    misfits = []
    checked = 0
    for jw in weights.joints:
        if not len(jw.indices) or jw.weights.sum() <= 0:
            continue
        j = skeleton.index(jw.name)
        centroid = (positions[jw.indices] * jw.weights[:, None]).sum(0) / jw.weights.sum()
        ends = [joints[c] for c in children.get(j, [])]
        if skeleton.parents[j] >= 0:
            parent = joints[skeleton.parents[j]]
            ends.append(parent)
            if j not in children:  # a leaf's bone is unknown: assume it goes on as far as its parent's
                ends.append(2 * joints[j] - parent)
        dist = min([_segment_distance(centroid, joints[j], e) for e in ends] or
                   [float(np.linalg.norm(centroid - joints[j]))])
        checked += 1
        if not dist <= FIT_THRESHOLD * size:  # a NaN distance is a misfit too
            misfits.append((dist, jw.name))
    if checked and misfits:
        misfits.sort(reverse=True)
        worst = listed([f"{name} {d:.1f}" for d, name in misfits], 5)
        r.warnings.append(
            f"the skeleton's base pose does not fit {mesh_name}: {len(misfits)} of {checked} weighted joints have "
            f"their vertices more than {FIT_THRESHOLD * size:.1f} units ({FIT_THRESHOLD:.0%} of the skeleton) "
            f"from their bones (worst: {worst}); the mesh was bound in another pose")
    else:
        r.notes.append(f"bind-pose fit: all {checked} weighted joints lie within {FIT_THRESHOLD:.0%} of the "
                       "skeleton's size of their vertices")
