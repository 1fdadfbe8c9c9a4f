"""The compiled palette blend (numba): the skinning equation for every GPU vertex at once.

The lab's tree path (:func:`engine.skinning.equation.joint_term`, plain numpy) is the reference the
tests compare it with. numba compiles it once per machine (``cache=True``).

Two forms of the same sum:

- ``_linear_blend``: per vertex, its influences' matrices summed, then applied (``(sum_j w_j M_j) v``). It is plain
  Python (``prange`` is ``range`` there): the benchmark's naive baseline runs it uncompiled, and the tests read it as
  the readable form.
- :func:`run_blend` (what the palette path runs): the lab's own order, ``sum_j w_j (M_j v)``, over **runs** of
  consecutive vertices that the same joints move (:func:`blend_runs`; the sample's 5,211 vertices are 51 runs). In
  a run every joint's matrix is one constant, so the loop over its vertices is a straight line over columns
  (:attr:`SkinData.bind_columns <engine.skinning.skin_data.SkinData.bind_columns>`) that LLVM turns into SIMD: about
  2.7 times the per-vertex form's speed on one core. Indices are unsigned, as LLVM vectorises no loop whose index
  may be negative (numba's wrap-around of negative indices).

:func:`morphed_blend` is :func:`run_blend` of a mesh with morph targets: each run's bind vertices are copied into a
small block that stays in L1, the active shapes' deltas that fall in the run are added there, and the run blends from
it.

:func:`crowd_blend` runs :func:`run_blend_serial` for every instance of a crowd, instances across the cores (here,
beside it, so that numba's cache, which checks only a kernel's own file, sees it change).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit, prange

PARALLEL_FROM = 40_000  # GPU vertices from which the blend runs on every core (threads cost ~20 µs to start)
RUN_LENGTH = 256  # vertices a run holds at most: its six result columns stay in L1 while its joints add to them
SHORT_RUNS = 8.0  # mean vertices a run below which the per-vertex form is quicker (neighbours that share no joints)


def _linear_blend(skin, normal, joints, weights, bind, out):  # pragma: no cover - compiled below
    """``v'_g = (sum_k w_gk M_j(g,k)) · v_g`` and ``n'_g = normalise((sum_k w_gk N_j(g,k)) · n_g)`` per GPU vertex.

    ``skin`` and ``normal`` (J+1, 12) are the palette (3x4 rows; the normal rotation's fourth column is 0);
    ``joints``/``weights`` (G, K) each GPU vertex's influences (weight 0 pads); ``bind`` (G, 6) its bind position
    and normal; the results go into columns 0-5 of ``out`` (G, 8), the interleaved float32 array that is uploaded
    (uv stays in 6-7).
    """
    for g in prange(bind.shape[0]):
        m0 = m1 = m2 = m3 = m4 = m5 = m6 = m7 = m8 = m9 = m10 = m11 = np.float32(0.0)
        n0 = n1 = n2 = n3 = n4 = n5 = n6 = n7 = n8 = np.float32(0.0)
        for k in range(joints.shape[1]):
            w = weights[g, k]
            if w == 0.0:
                continue
            a = skin[joints[g, k]]
            m0 += w * a[0]
            m1 += w * a[1]
            m2 += w * a[2]
            m3 += w * a[3]
            m4 += w * a[4]
            m5 += w * a[5]
            m6 += w * a[6]
            m7 += w * a[7]
            m8 += w * a[8]
            m9 += w * a[9]
            m10 += w * a[10]
            m11 += w * a[11]
            b = normal[joints[g, k]]  # three rows of four
            n0 += w * b[0]
            n1 += w * b[1]
            n2 += w * b[2]
            n3 += w * b[4]
            n4 += w * b[5]
            n5 += w * b[6]
            n6 += w * b[8]
            n7 += w * b[9]
            n8 += w * b[10]
        x, y, z = bind[g, 0], bind[g, 1], bind[g, 2]
        out[g, 0] = m0 * x + m1 * y + m2 * z + m3
        out[g, 1] = m4 * x + m5 * y + m6 * z + m7
        out[g, 2] = m8 * x + m9 * y + m10 * z + m11
        x, y, z = bind[g, 3], bind[g, 4], bind[g, 5]
        nx, ny, nz = n0 * x + n1 * y + n2 * z, n3 * x + n4 * y + n5 * z, n6 * x + n7 * y + n8 * z
        length = np.sqrt(nx * nx + ny * ny + nz * nz)
        if length > 0.0:
            nx, ny, nz = nx / length, ny / length, nz / length
        out[g, 3], out[g, 4], out[g, 5] = nx, ny, nz


linear_blend_serial = njit(cache=True, fastmath=True)(_linear_blend)
linear_blend_parallel = njit(cache=True, fastmath=True, parallel=True)(_linear_blend)


class BlendRuns(NamedTuple):
    """The palette blend's layout: runs of at most :data:`RUN_LENGTH` consecutive GPU vertices moved by the same
    joints."""

    runs: np.ndarray  # (R,4) int64: first vertex, end, first place in ``joints``, how many joints
    joints: np.ndarray  # (S,) int64: each run's joints, run after run
    weights: np.ndarray  # (K,G) float32: each vertex's weight for its run's k-th joint


def blend_runs(joints: np.ndarray, weights: np.ndarray, run_length: int = RUN_LENGTH) -> BlendRuns:
    """The runs of an influence table (``joints``/``weights`` (G,K), weight 0 pads)."""
    count, k = joints.shape
    key = np.sort(np.where(weights > 0, joints, -1), axis=1)
    new = np.ones(count, bool)
    new[1:] = (key[1:] != key[:-1]).any(axis=1)
    starts = np.flatnonzero(new)
    ends = np.append(starts[1:], count)
    runs, run_joints = [], []
    run_weights = np.zeros((k, count), np.float32)
    for start, end in zip(starts.tolist(), ends.tolist(), strict=True):
        used = [int(j) for j in key[start] if j >= 0]
        for slot, joint in enumerate(used):
            run_weights[slot, start:end] = np.where(joints[start:end] == joint, weights[start:end], 0).sum(axis=1)
        for first in range(start, end, run_length):
            runs.append((first, min(first + run_length, end), len(run_joints), len(used)))
            run_joints.extend(used)
    return BlendRuns(np.array(runs, np.int64).reshape(-1, 4), np.array(run_joints, np.int64),
                     run_weights)


@njit(fastmath=True, inline="always")
def _rows(r0, r1, r2, a, b, c, w, m, moved, start, first, n, add):  # pragma: no cover - compiled
    """``r_k[q] (=|+=) w[g] (m[4k] a[i] + m[4k+1] b[i] + m[4k+2] c[i] + m[4k+3])`` for k = 0, 1, 2 (the fourth column
    only if ``moved``: positions are moved, normals turned) for the run's ``n`` vertices ``g = start + q``, whose bind
    components are at ``i = first + q`` (the bind columns: ``first = start``; a run's own copy: 0). The three rows in
    one pass read each bind component once (six passes of one row read it three times: 20% slower)."""
    m0, m1, m2, m4, m5, m6, m8, m9, m10 = m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10]
    zero = np.float32(0.0)
    m3, m7, m11 = (m[3], m[7], m[11]) if moved else (zero, zero, zero)
    if add:
        for q in range(n):
            g, i = start + q, first + q
            x, y, z, wg = a[i], b[i], c[i], w[g]
            r0[q] += wg * (x * m0 + y * m1 + z * m2 + m3)
            r1[q] += wg * (x * m4 + y * m5 + z * m6 + m7)
            r2[q] += wg * (x * m8 + y * m9 + z * m10 + m11)
    else:
        for q in range(n):
            g, i = start + q, first + q
            x, y, z, wg = a[i], b[i], c[i], w[g]
            r0[q] = wg * (x * m0 + y * m1 + z * m2 + m3)
            r1[q] = wg * (x * m4 + y * m5 + z * m6 + m7)
            r2[q] = wg * (x * m8 + y * m9 + z * m10 + m11)


@njit(fastmath=True, inline="always")
def _unit(x, y, z, n):  # pragma: no cover - compiled
    """Normalise the normals (x, y, z) of a run in place (a zero one stays zero)."""
    for q in range(n):
        length = np.sqrt(x[q] * x[q] + y[q] * y[q] + z[q] * z[q])
        inv = np.float32(1.0) / length if length > 0.0 else np.float32(0.0)
        x[q], y[q], z[q] = x[q] * inv, y[q] * inv, z[q] * inv


@njit(fastmath=True, inline="always")
def _blend_run(skin, normal, runs, run_joints, run_weights, columns, out, r, result):  # pragma: no cover
    """Run ``r``: each of its joints adds ``w (M v, N n)`` to the six ``result`` columns, then they go to ``out``."""
    _blend_run_from(skin, normal, runs, run_joints, run_weights, columns, np.uint64(runs[r, 0]), out, r, result)


@njit(fastmath=True, inline="always")
def _blend_run_from(skin, normal, runs, run_joints, run_weights, columns, first, out, r, result):  # pragma: no cover
    """:func:`_blend_run` with the run's bind components at ``columns[:, first:]``."""
    zero = np.float32(0.0)
    start, n = np.uint64(runs[r, 0]), np.uint64(runs[r, 1] - runs[r, 0])
    bx, by, bz, nx, ny, nz = columns[0], columns[1], columns[2], columns[3], columns[4], columns[5]
    if runs[r, 3] == 0:  # vertices no weight moves (SkinData gives them the root's slot; a bare table may not)
        result[:, :n] = zero
    for k in range(runs[r, 3]):
        j = np.uint64(run_joints[runs[r, 2] + k])
        w, add = run_weights[np.uint64(k)], k > 0
        _rows(result[0], result[1], result[2], bx, by, bz, w, skin[j], True, start, first, n, add)
        _rows(result[3], result[4], result[5], nx, ny, nz, w, normal[j], False, start, first, n, add)
    _unit(result[3], result[4], result[5], n)
    for q in range(n):
        g = start + q
        out[g, 0], out[g, 1], out[g, 2] = result[0, q], result[1, q], result[2, q]
        out[g, 3], out[g, 4], out[g, 5] = result[3, q], result[4, q], result[5, q]


@njit(fastmath=True, inline="always")
def _morphed_run(skin, normal, runs, run_joints, run_weights, columns, run_pieces, pieces, delta_columns,
                 shape_weights, out, r, result, morphed):  # pragma: no cover - compiled
    """Run ``r`` of the blend with the morph shapes at ``shape_weights`` added to its bind components first, in
    ``morphed`` (6, RUN_LENGTH): its pieces (:func:`engine.skinning.morphs.blend_pieces`) are the shapes' deltas
    that fall in it. A run no active shape moves blends from the bind columns."""
    start, n = np.uint64(runs[r, 0]), np.uint64(runs[r, 1] - runs[r, 0])
    for c in range(6):
        source, target = columns[c], morphed[c]
        for q in range(n):
            target[q] = source[start + q]
    for p in range(np.uint64(run_pieces[r]), np.uint64(run_pieces[r + 1])):
        w = np.float32(shape_weights[pieces[p, 0]])
        if w == 0.0:
            continue
        at, length, first = np.uint64(pieces[p, 1]), np.uint64(pieces[p, 2]), np.uint64(pieces[p, 3])
        x0, x1, x2, x3, x4, x5 = morphed[0], morphed[1], morphed[2], morphed[3], morphed[4], morphed[5]
        d0, d1, d2 = delta_columns[0], delta_columns[1], delta_columns[2]
        d3, d4, d5 = delta_columns[3], delta_columns[4], delta_columns[5]
        for i in range(length):
            q, f = at + i, first + i
            x0[q] += w * d0[f]
            x1[q] += w * d1[f]
            x2[q] += w * d2[f]
            x3[q] += w * d3[f]
            x4[q] += w * d4[f]
            x5[q] += w * d5[f]
    _blend_run_from(skin, normal, runs, run_joints, run_weights, morphed, np.uint64(0), out, r, result)


@njit(cache=True, fastmath=True)
def run_blend_serial(skin, normal, runs, run_joints, run_weights, columns, out):  # pragma: no cover - compiled
    """The palette blend run by run (:func:`blend_runs`): ``v'_g = sum_j w_gj (M_j v_g)``, ``n'_g`` the normalised
    ``sum_j w_gj (N_j n_g)``, into columns 0-5 of ``out`` (G,8) (uv stays in 6-7); ``columns`` (6,G) is the bind
    position and normal by component."""
    result = np.empty((6, RUN_LENGTH), np.float32)
    for r in range(runs.shape[0]):
        _blend_run(skin, normal, runs, run_joints, run_weights, columns, out, r, result)


@njit(cache=True, fastmath=True, parallel=True)
def run_blend_parallel(skin, normal, runs, run_joints, run_weights, columns, out):  # pragma: no cover - compiled
    """:func:`run_blend_serial` with the runs spread across the cores (each block of runs has its own columns)."""
    blocks = 64
    for b in prange(blocks):
        result = np.empty((6, RUN_LENGTH), np.float32)
        for r in range(b * runs.shape[0] // blocks, (b + 1) * runs.shape[0] // blocks):
            _blend_run(skin, normal, runs, run_joints, run_weights, columns, out, r, result)


@njit(cache=True, fastmath=True)
def morphed_blend_serial(skin, normal, runs, run_joints, run_weights, columns, run_pieces, pieces, delta_columns,
                         shape_weights, out):  # pragma: no cover - compiled
    """:func:`run_blend_serial` of the morphed bind mesh, ``v_g + sum_k m_k Δ_kg``, each run's morphed vertices
    made where the blend reads them (no morphed copy of the whole mesh)."""
    result = np.empty((6, RUN_LENGTH), np.float32)
    morphed = np.empty((6, RUN_LENGTH), np.float32)
    for r in range(runs.shape[0]):
        _morphed_run(skin, normal, runs, run_joints, run_weights, columns, run_pieces, pieces, delta_columns,
                     shape_weights, out, r, result, morphed)


@njit(cache=True, fastmath=True, parallel=True)
def morphed_blend_parallel(skin, normal, runs, run_joints, run_weights, columns, run_pieces, pieces, delta_columns,
                           shape_weights, out):  # pragma: no cover - compiled
    """:func:`morphed_blend_serial` with the runs spread across the cores."""
    blocks = 64
    for b in prange(blocks):
        result = np.empty((6, RUN_LENGTH), np.float32)
        morphed = np.empty((6, RUN_LENGTH), np.float32)
        for r in range(b * runs.shape[0] // blocks, (b + 1) * runs.shape[0] // blocks):
            _morphed_run(skin, normal, runs, run_joints, run_weights, columns, run_pieces, pieces, delta_columns,
                         shape_weights, out, r, result, morphed)


def runs_pay(layout: BlendRuns, vertex_count: int) -> bool:
    """Whether the blend by runs is the quicker form for this layout (runs of :data:`SHORT_RUNS` vertices or more)."""
    return vertex_count >= SHORT_RUNS * len(layout.runs)


def morphed_blend(skin, normal, layout: BlendRuns, pieces, shape_weights, columns, out) -> None:
    """The palette blend by runs of the bind mesh with morph shapes added (:func:`morphed_blend_serial`, on every core
    for large meshes); ``pieces`` is :func:`engine.skinning.morphs.blend_pieces`' (run offsets, pieces, deltas)."""
    kernel = morphed_blend_parallel if columns.shape[1] >= PARALLEL_FROM else morphed_blend_serial
    kernel(skin, normal, layout.runs, layout.joints, layout.weights, columns, *pieces, shape_weights, out)


def run_blend(skin, normal, layout: BlendRuns, columns, out) -> None:
    """The palette blend (:func:`run_blend_serial`), on every core for large meshes (see :data:`PARALLEL_FROM`)."""
    kernel = run_blend_parallel if columns.shape[1] >= PARALLEL_FROM else run_blend_serial
    kernel(skin, normal, layout.runs, layout.joints, layout.weights, columns, out)


def palette_blend(skin, normal, layout: BlendRuns, joints, weights, columns, out) -> None:
    """The palette blend by runs (:func:`run_blend`), or per vertex (the compiled ``_linear_blend``) where the runs
    are too short to pay: a mesh whose neighbouring vertices share no joints (random weights, runs of one vertex) is
    3.5x quicker so, while a character's (runs of 80) is 4x quicker by runs."""
    if runs_pay(layout, columns.shape[1]):
        run_blend(skin, normal, layout, columns, out)
        return
    kernel = linear_blend_parallel if columns.shape[1] >= PARALLEL_FROM else linear_blend_serial
    kernel(skin, normal, joints, weights, columns.T, out)


@njit(cache=True, fastmath=True, parallel=True)
def crowd_blend(palette, runs, run_joints, run_weights, columns, out, active):  # pragma: no cover - compiled
    """The palette blend of every active instance, instances spread across the cores."""
    for i in prange(palette.shape[0]):
        if active[i]:
            run_blend_serial(palette[i, 0], palette[i, 1], runs, run_joints, run_weights, columns, out[i])


@njit(cache=True, fastmath=True, parallel=True)
def crowd_linear_blend(palette, joints, weights, bind, out, active):  # pragma: no cover - compiled
    """:func:`crowd_blend` in the per-vertex form (``linear_blend_serial`` per instance), for meshes whose runs are
    too short to pay (:func:`runs_pay`)."""
    for i in prange(palette.shape[0]):
        if active[i]:
            linear_blend_serial(palette[i, 0], palette[i, 1], joints, weights, bind, out[i])


def crowd_skin(palette, layout: BlendRuns, joints, weights, columns, out, active) -> None:
    """Every active instance's palette blend (``palette`` (N,2,J+1,12), ``out`` (N,G,8)) in one parallel call: by
    runs (:func:`crowd_blend`), or per vertex where the runs are too short to pay, as one character's
    :func:`palette_blend` chooses."""
    if runs_pay(layout, columns.shape[1]):
        crowd_blend(palette, layout.runs, layout.joints, layout.weights, columns, out, active)
    else:
        crowd_linear_blend(palette, joints, weights, columns.T, out, active)
