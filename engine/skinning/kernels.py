"""The compiled palette blend (numba): the skinning equation for every GPU vertex at once.

The lab's tree path (:func:`engine.skinning.equation.joint_term`, plain numpy) is the reference the
tests compare it with. numba compiles it once per machine (``cache=True``); ``_linear_blend`` itself
is plain Python (``prange`` is ``range`` there): the benchmark's naive baseline runs it uncompiled.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

PARALLEL_FROM = 40_000  # GPU vertices from which the blend runs on every core (threads cost ~20 µs to start)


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


def linear_blend(skin, normal, joints, weights, bind, out) -> None:
    """The palette blend, on every core for large meshes (see :data:`PARALLEL_FROM`)."""
    kernel = linear_blend_parallel if len(bind) >= PARALLEL_FROM else linear_blend_serial
    kernel(skin, normal, joints, weights, bind, out)
