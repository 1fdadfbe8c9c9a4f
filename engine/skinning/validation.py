"""Do a mesh, a weights file and an HTR skeleton fit together? A report of errors and warnings."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from engine.animation.clip import Skeleton
from engine.errors import MismatchError, listed
from engine.formats.weights import SkinWeights
from engine.skinning.bind_fit import check_fit
from engine.skinning.binding import SUM_TOLERANCE, rows_of, weight_table, weighted_rows
from engine.skinning.vertex_match import duplicate_shell, match_vertices, repeated_half

__all__ = ["Report", "validate", "listed"]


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


def validate(positions: np.ndarray, weights: SkinWeights, skeleton: Skeleton, mesh_name: str = "mesh",
             bind: str = "auto") -> Report:
    """Check vertex counts and indices, joint names, weight sums, unweighted and duplicated vertices, and whether
    the skeleton's base pose can be the mesh's bind pose (``bind``: how weights meet ``v`` lines, as for load)."""
    r = Report()
    n = len(positions)
    r.notes.append(f"{mesh_name}: {n} vertices; weights: {len(weights.joints)} joints; "
                   f"skeleton: {len(skeleton)} joints")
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
    columns = [skeleton.index(j) if j in skeleton else len(skeleton) for j in weights.joint_names]
    table = weight_table(weights, columns, len(skeleton) + 1)  # the last column: joints not in the skeleton
    try:
        match = match_vertices(positions, weighted_rows(table), weights.points, bind, str(weights.path or "weights"),
                               mesh_name)
    except MismatchError as exc:
        r.errors.append(str(exc))
        return r
    if match.mode == "index" and weights.max_index >= n:
        r.errors.append(f"the weights name vertex {weights.max_index} but {mesh_name} has only {n} vertices")
    if match.mode == "position":
        r.notes.append("the v lines are in another order than the weights' <points>: bound by position")
    twice = repeated_half(np.asarray(positions, float))
    if len(match.filled):
        shell = duplicate_shell(match.filled, match.donors) or twice
        if shell:
            r.warnings.append(f"{shell}; the copy's {len(match.filled)} unweighted vertices take the weights of the "
                              "vertices they stand on")
        else:
            r.notes.append(f"{len(match.filled)} unweighted vertices coincide with weighted ones and take their weights")
    elif twice:
        r.warnings.append(f"{twice}: every vertex is drawn twice, on the same spot")
    matrix = rows_of(table, match.source)
    sums = np.asarray(matrix.sum(axis=1)).ravel()
    off = (sums > 0) & (np.abs(sums - 1) > SUM_TOLERANCE)
    if off.any():
        lo, hi = sums[off].min(), sums[off].max()
        r.warnings.append(f"{int(off.sum())} vertices have weights summing to {lo:.3f}..{hi:.3f}, not 1 "
                          "(they will be normalised)")
    if (sums <= 0).any():
        r.warnings.append(f"{int((sums <= 0).sum())} vertices have no weight (they follow the character's root): "
                          f"v {listed([str(int(v) + 1) for v in np.nonzero(sums <= 0)[0]], 6)}")
    counts = np.diff(matrix.tocsr().indptr)
    r.notes.append(f"influences per vertex: at most {int(counts.max()) if n else 0}; weight sums "
                   f"{sums.min() if n else 0:.3f}..{sums.max() if n else 0:.3f}")
    if not (np.isfinite(skeleton.bind_world).all() and np.isfinite(positions).all()):
        r.errors.append("the bind pose or the mesh holds numbers too large to compute with (not finite)")
    if not r.errors:
        fit = check_fit(positions, matrix[:, : len(skeleton)], skeleton, mesh_name)
        r.errors += [fit.error] if fit.error else []
        r.warnings += fit.warnings
        r.notes += fit.notes
    return r
