"""Which row of a weights file each ``v`` line of a mesh takes: by index, by position, and coincident vertices.

Files as people have them do not always index their weights one-to-one: a course mesh holds its shell twice
(the second copy unweighted), exporters split seams into vertices that stand on one point, and a mesh may
list its ``v`` lines in another order than the weights' ``<points>``. :func:`match_vertices` says, for every
``v`` line, which weighted vertex it takes its weights from, and why, in lines a person can read.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from engine.errors import MismatchError

BIND_MODES = ("auto", "index", "position")
COINCIDE = 1e-5  # share of the mesh's size within which two vertices stand on one point


@dataclass
class VertexMatch:
    """``source`` (V,): the weights row (a vertex index of the weights file) each ``v`` line takes, -1 for none.

    ``mode`` is how the rows were matched (``"index"`` or ``"position"``); ``filled`` the ``v`` lines that had no
    weight of their own and take those of a weighted vertex on the same point (``donors``, v lines)."""

    source: np.ndarray
    mode: str
    filled: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    donors: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    unweighted: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))

    def findings(self) -> list[str]:
        """One line for each thing worth saying: a reorder by position, a duplicated shell, vertices left unweighted."""
        out = []
        if self.mode == "position":
            out.append("the v lines are in another order than the weights' <points>: bound by position")
        if len(self.filled):
            out.append(f"{len(self.filled)} unweighted vertices coincide with weighted ones and take their weights"
                       + (f" ({shell})" if (shell := duplicate_shell(self.filled, self.donors)) else ""))
        if len(self.unweighted):
            out.append(f"{len(self.unweighted)} vertices have no weight (they follow the character's root)")
        return out


def mesh_size(positions: np.ndarray) -> float:
    """The largest extent of the mesh's bounding box (0 for an empty mesh)."""
    return float(np.ptp(positions, axis=0).max()) if len(positions) else 0.0


def duplicate_shell(filled: np.ndarray, donors: np.ndarray) -> str | None:
    """``"v 2375–4748 repeat v 1–2374: the mesh is in the file twice"`` when the filled vertices are one contiguous
    run of ``v`` lines copying another run in order (1-based, as an OBJ counts), else None."""
    if len(filled) < 3:
        return None
    order = np.argsort(filled)
    f, d = filled[order], donors[order]
    if not ((np.diff(f) == 1).all() and (np.diff(d) == 1).all()):
        return None
    return f"v {f[0] + 1}–{f[-1] + 1} repeat v {d[0] + 1}–{d[-1] + 1}: the mesh is in the file twice"


def repeated_half(positions: np.ndarray, tolerance: float = 1e-5) -> str | None:
    """``"v 2375–4748 repeat v 1–2374: the mesh is in the file twice"`` when the second half of the ``v`` lines
    repeats the first, in order, within ``tolerance`` of the mesh's size (whatever the faces and the weights do),
    else None."""
    n = len(positions)
    if n < 6 or n % 2:
        return None
    half = n // 2
    if np.abs(positions[half:] - positions[:half]).max() > tolerance * max(mesh_size(positions), 1e-12):
        return None
    return f"v {half + 1}–{n} repeat v 1–{half}: the mesh is in the file twice"


def position_rows(positions: np.ndarray, points: np.ndarray, tolerance: float) -> tuple[np.ndarray, float, int]:
    """For each ``v`` line the nearest weights point, the worst distance, and the ``v`` line that has it."""
    distance, rows = cKDTree(points).query(positions)
    worst = int(np.argmax(distance)) if len(distance) else 0
    return rows.astype(np.int64), float(distance[worst]) if len(distance) else 0.0, worst


def match_vertices(positions: np.ndarray, weighted_rows: np.ndarray, points: np.ndarray, bind: str = "auto",
                   source_name: str = "weights", mesh_name: str = "the mesh") -> VertexMatch:
    """The weights row of every ``v`` line (``positions`` (V,3)), for the rows that carry weight
    (``weighted_rows``, sorted) and the weights file's ``points`` (its shape, may be empty).

    - ``index``: ``v`` line i takes row i (the lab's rule);
    - ``position``: each ``v`` line takes the nearest point's row; every line must have one within
      :data:`COINCIDE` of the mesh's size, or it is a :class:`MismatchError`;
    - ``auto``: by index, unless the points are this mesh in another order (then by position); then unweighted
      ``v`` lines that stand on a weighted one take its weights.
    """
    if bind not in BIND_MODES:
        raise ValueError(f"unknown bind mode {bind!r}; expected one of {', '.join(BIND_MODES)}")
    n = len(positions)
    tolerance = COINCIDE * max(mesh_size(positions), 1e-12)
    mode = "index" if bind == "index" else "position"
    if bind != "index":
        if not len(points):
            if bind == "position":
                raise MismatchError(f"{source_name}: --bind position needs the weights' <points>, and the file has none")
            mode = "index"
        else:
            m = min(n, len(points))
            in_order = m > 0 and float(np.abs(positions[:m] - points[:m]).max()) <= tolerance
            rows, worst, at = position_rows(positions, points, tolerance)
            if bind == "position" and worst > tolerance:
                raise MismatchError(
                    f"{source_name}: --bind position: v line {at + 1} of {mesh_name} is {worst:.4g} from the nearest "
                    f"<point> (at most {tolerance:.2g} expected): the points are not this mesh in this pose; use "
                    "--bind index")
            mode = "position" if bind == "position" or (not in_order and worst <= tolerance) else "index"
    source = rows if mode == "position" else np.arange(n, dtype=np.int64)
    has_weight = np.isin(source, weighted_rows)
    source = np.where(has_weight, source, -1)
    match = VertexMatch(source, mode)
    if bind == "auto" and has_weight.any() and not has_weight.all():
        weighted = np.nonzero(has_weight)[0]
        lonely = np.nonzero(~has_weight)[0]
        distance, nearest = cKDTree(positions[weighted]).query(positions[lonely])
        close = distance <= tolerance
        match.filled, match.donors = lonely[close], weighted[nearest[close]]
        source[match.filled] = source[match.donors]
    match.unweighted = np.nonzero(source < 0)[0]
    return match
