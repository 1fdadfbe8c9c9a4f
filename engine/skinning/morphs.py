"""Morph targets laid out for skinning: each shape's deltas per GPU vertex, and the morphed bind mesh per frame.

``v'_i = sum_j w_ji · T_j^W · (T_j^Bind)^-1 · (v_i + sum_k m_k Δ_ki)``: the inner sum makes a morphed bind vertex,
which every path then skins as it skins the bind vertex.

- :func:`morphed_rows` is the inner sum in plain numpy (the tree path's, the reference);
- :func:`add_morphs` is the same sum in one compiled pass over the active shapes, into the bind columns the dual
  quaternions read: each shape's rows are cut into runs of consecutive GPU vertices (small gaps filled with zero
  deltas), so that each run is six straight loops the compiler turns into SIMD (:attr:`GpuMorphs.kernel_layout`);
- :func:`blend_pieces` cuts those runs again at the palette blend's runs, so that the linear palette path morphs each
  blend run's vertices where the blend reads them (:func:`engine.skinning.kernels.morphed_blend`: no morphed copy of
  the whole mesh is written and read again);
- :meth:`GpuMorphs.texture` lays the deltas out for the vertex shader (two RGBA32F texels per vertex and shape).

:class:`MorphWeights` is a character's ``morphs``: its channel weights by name, a view of its pose's.
"""

from __future__ import annotations

from collections.abc import Iterator, MutableMapping
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numba import njit

from engine.formats.morph_targets import MorphTargets


@dataclass
class GpuMorphs:
    """The shapes of :class:`MorphTargets` on GPU vertices: shape ``s`` moves vertices ``rows[offsets[s]:offsets[s+1]]``
    by ``deltas`` (N,6) float32 (position, then normal)."""

    targets: MorphTargets
    offsets: np.ndarray
    rows: np.ndarray
    deltas: np.ndarray
    vertex_count: int

    @classmethod
    def build(cls, targets: MorphTargets, positions: np.ndarray, triangles: np.ndarray,
              corner_v: np.ndarray) -> GpuMorphs:
        """Each shape's position and normal deltas (the file's, or made from the positions) on the GPU vertices of the
        v lines it moves (``corner_v``: each GPU vertex's v line)."""
        count = len(positions)
        normals = targets.normal_deltas(positions, triangles)
        offsets, rows, deltas = [0], [], []
        for s, shape in enumerate(targets.shapes):
            per_v = np.zeros((count, 6))
            per_v[shape.indices, :3] = shape.positions
            normal_rows, normal_deltas = normals[s]
            per_v[normal_rows, 3:] = normal_deltas
            moved = np.flatnonzero((per_v != 0).any(axis=1)[corner_v])
            rows.append(moved)
            deltas.append(per_v[corner_v[moved]])
            offsets.append(offsets[-1] + len(moved))
        return cls(targets, np.array(offsets, np.int64), np.concatenate(rows).astype(np.int64) if rows else
                   np.zeros(0, np.int64), np.vstack(deltas).astype(np.float32) if deltas else np.zeros((0, 6), np.float32),
                   len(corner_v))

    @property
    def shape_count(self) -> int:
        return len(self.offsets) - 1

    @cached_property
    def kernel_layout(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """What :func:`add_morphs` reads: shape ``s`` is runs ``shape_runs[s]:shape_runs[s+1]``; run ``q`` moves GPU
        vertices ``starts[q] : starts[q] + lengths[q]`` by ``columns[:, firsts[q] : firsts[q] + lengths[q]]`` (the
        deltas by component, (6,N) float32, zero where a gap of at most RUN_GAP vertices was filled)."""
        shape_runs, starts, lengths, firsts, pieces = [0], [], [], [], []
        first = 0
        for s in range(self.shape_count):
            a, b = self.offsets[s], self.offsets[s + 1]
            order = np.argsort(self.rows[a:b], kind="stable")
            rows, deltas = self.rows[a:b][order], self.deltas[a:b][order]
            cuts = np.flatnonzero(np.diff(rows) > RUN_GAP) + 1
            for run_rows, run_deltas in zip(np.split(rows, cuts), np.split(deltas, cuts), strict=True):
                if not len(run_rows):
                    continue
                length = int(run_rows[-1] - run_rows[0] + 1)
                dense = np.zeros((length, 6), np.float32)
                dense[run_rows - run_rows[0]] = run_deltas
                starts.append(int(run_rows[0]))
                lengths.append(length)
                firsts.append(first)
                pieces.append(dense)
                first += length
            shape_runs.append(len(starts))
        columns = np.ascontiguousarray(np.vstack(pieces).T) if pieces else np.zeros((6, 0), np.float32)
        return (np.array(shape_runs, np.int64), np.array(starts, np.uint32), np.array(lengths, np.uint32),
                np.array(firsts, np.uint32), columns)

    @cached_property
    def texture(self) -> np.ndarray:
        """(S·G·2, 4) float32: for shape ``s`` and GPU vertex ``g``, texel ``2 (s G + g)`` its position delta and
        ``2 (s G + g) + 1`` its normal delta (what the vertex shader fetches)."""
        dense = np.zeros((self.shape_count, self.vertex_count, 2, 4), np.float32)
        for s in range(self.shape_count):
            a, b = self.offsets[s], self.offsets[s + 1]
            dense[s, self.rows[a:b], 0, :3] = self.deltas[a:b, :3]
            dense[s, self.rows[a:b], 1, :3] = self.deltas[a:b, 3:]
        return dense.reshape(-1, 4)


def morphed_rows(bind_rows: np.ndarray, morphs: GpuMorphs, shape_weights: np.ndarray) -> np.ndarray:
    """(G,6) the bind position and normal of every GPU vertex with ``m_k Δ_k`` of each shape added (plain numpy)."""
    out = np.array(bind_rows, dtype=np.float32)
    for s in np.flatnonzero(shape_weights):
        a, b = morphs.offsets[s], morphs.offsets[s + 1]
        out[morphs.rows[a:b]] += np.float32(shape_weights[s]) * morphs.deltas[a:b]  # (a shape's rows are distinct)
    return out


def blend_pieces(kernel_layout, runs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """What :func:`engine.skinning.kernels.morphed_blend` reads: the shapes' runs (:attr:`GpuMorphs.kernel_layout`)
    cut at the blend's runs (``runs`` (R,4), :class:`~engine.skinning.kernels.BlendRuns`). Blend run ``r`` has pieces
    ``run_pieces[r]:run_pieces[r+1]``; a piece is (shape, first vertex in the run, length, first delta column)."""
    shape_runs, starts, lengths, firsts, columns = kernel_layout
    run_starts, run_ends = runs[:, 0], runs[:, 1]
    pieces = []
    for s in range(len(shape_runs) - 1):
        for q in range(shape_runs[s], shape_runs[s + 1]):
            a, n, f = int(starts[q]), int(lengths[q]), int(firsts[q])
            first_run = int(np.searchsorted(run_starts, a, side="right")) - 1
            last_run = int(np.searchsorted(run_starts, a + n - 1, side="right")) - 1
            for r in range(first_run, last_run + 1):
                lo, hi = max(a, int(run_starts[r])), min(a + n, int(run_ends[r]))
                if hi > lo and columns[:, f + lo - a:f + hi - a].any():  # (a stretch of filled gap moves nothing)
                    pieces.append((r, s, lo - int(run_starts[r]), hi - lo, f + lo - a))
    table = np.array(sorted(pieces, key=lambda piece: piece[0]), np.int64).reshape(-1, 5)
    run_pieces = np.searchsorted(table[:, 0], np.arange(len(runs) + 1)).astype(np.int64)
    return run_pieces, np.ascontiguousarray(table[:, 1:]), columns


RUN_GAP = 32  # a gap of at most this many GPU vertices in a shape's run is filled with zeros (fewer, longer runs)


@njit(cache=True, fastmath=True)
def add_morphs(bind_columns, shape_runs, starts, lengths, firsts, delta_columns, active, weights,
               out):  # pragma: no cover - compiled
    """``out`` (6,G) = the bind columns plus ``weights[k] · Δ`` of each ``active[k]`` shape, in one pass over the
    shapes' runs (:attr:`GpuMorphs.kernel_layout`): in a run, each component is one straight loop."""
    source, target = bind_columns.ravel(), out.ravel()
    for i in range(source.shape[0]):
        target[i] = source[i]
    for k in range(active.shape[0]):
        s, w = active[k], np.float32(weights[k])
        for q in range(np.uint64(shape_runs[s]), np.uint64(shape_runs[s + 1])):
            a, n, f = np.uint64(starts[q]), np.uint64(lengths[q]), np.uint64(firsts[q])
            for c in range(6):
                x, d = out[c, a:a + n], delta_columns[c, f:f + n]
                for i in range(n):
                    x[i] += w * d[i]


class MorphWeights(MutableMapping):
    """``character.morphs``: each morph target's weight by name (``character.morphs["Smile"] = 0.7``), a view of the
    character's pose (an Animator playing a clip with weight tracks sets the tracks' targets every frame)."""

    def __init__(self, character) -> None:
        self.character = character

    @property
    def targets(self) -> MorphTargets | None:
        morphs = self.character.data.morphs
        return None if morphs is None else morphs.targets

    @property
    def names(self) -> list[str]:
        targets = self.targets
        return [] if targets is None else list(targets.names)

    def _index(self, name: str) -> int:
        targets = self.targets
        if targets is None:
            raise KeyError(f"{self.character.name!r} has no morph targets")
        return targets.index(name)

    def __getitem__(self, name: str) -> float:
        """The weight as the pose holds it (float32, for the GPU's upload), as its shortest decimal: 0.3 set, 0.3 read."""
        return float(str(self.character.pose.morph_weights[self._index(name)]))

    def __setitem__(self, name: str, weight: float) -> None:
        weight = float(weight)
        if not np.isfinite(weight):
            raise ValueError(f"morph target {name!r}: a weight must be a finite number, got {weight}")
        self.character.pose.morph_weights[self._index(name)] = weight
        self.character.pose.dirty = True
        self.character._tell_crowd()

    def __delitem__(self, name: str) -> None:
        self[name] = 0.0

    def __iter__(self) -> Iterator[str]:
        return iter(self.names)

    def __len__(self) -> int:
        return len(self.names)

    def __repr__(self) -> str:
        return f"MorphWeights({dict(self)})"
