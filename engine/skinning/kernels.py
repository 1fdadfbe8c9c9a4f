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

    ``skin`` (J+1, 12) and ``normal`` (J+1, 9) are the palette; ``joints``/``weights`` (G, K) each GPU
    vertex's influences (weight 0 pads); ``bind`` (G, 6) its bind position and normal; the results go into
    columns 0-5 of ``out`` (G, 8), the interleaved float32 array that is uploaded (uv stays in 6-7).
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
            b = normal[joints[g, k]]
            n0 += w * b[0]
            n1 += w * b[1]
            n2 += w * b[2]
            n3 += w * b[3]
            n4 += w * b[4]
            n5 += w * b[5]
            n6 += w * b[6]
            n7 += w * b[7]
            n8 += w * b[8]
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


@njit(cache=True, fastmath=True)
def dual_quaternion_palette(skin, dq, scale):  # pragma: no cover - compiled
    """Per joint (rows of the palette ``skin`` (J+1,12)): its unit dual quaternion (8) and scale/shear matrix (9),
    ``M = [R | t] · S`` with R from the polar decomposition (Newton's iteration) of the 3x3 part."""
    a = np.empty((3, 3))
    r = np.empty((3, 3))
    for j in range(skin.shape[0]):
        for i in range(3):
            for c in range(3):
                a[i, c] = skin[j, 4 * i + c]
                r[i, c] = a[i, c]
        det = a[0, 0] * (a[1, 1] * a[2, 2] - a[1, 2] * a[2, 1]) - a[0, 1] * (a[1, 0] * a[2, 2] - a[1, 2] * a[2, 0]) \
            + a[0, 2] * (a[1, 0] * a[2, 1] - a[1, 1] * a[2, 0])
        uniform = np.cbrt(det)  # a rotation times a uniform scale (every HTR joint): R = A / s at once
        off = 0.0
        for i in range(3):
            for c in range(3):
                dot = a[0, i] * a[0, c] + a[1, i] * a[1, c] + a[2, i] * a[2, c]
                off = max(off, abs(dot - (uniform * uniform if i == c else 0.0)))
        iterations = 0 if off <= 1e-6 * uniform * uniform else 12
        if iterations == 0:
            for i in range(3):
                for c in range(3):
                    r[i, c] = a[i, c] / uniform
        for _ in range(iterations):  # R <- (R + R^-T) / 2
            c00, c01, c02 = r[1, 1] * r[2, 2] - r[1, 2] * r[2, 1], r[1, 2] * r[2, 0] - r[1, 0] * r[2, 2], \
                r[1, 0] * r[2, 1] - r[1, 1] * r[2, 0]
            c10, c11, c12 = r[2, 1] * r[0, 2] - r[2, 2] * r[0, 1], r[2, 2] * r[0, 0] - r[2, 0] * r[0, 2], \
                r[2, 0] * r[0, 1] - r[2, 1] * r[0, 0]
            c20, c21, c22 = r[0, 1] * r[1, 2] - r[0, 2] * r[1, 1], r[0, 2] * r[1, 0] - r[0, 0] * r[1, 2], \
                r[0, 0] * r[1, 1] - r[0, 1] * r[1, 0]
            det = r[0, 0] * c00 + r[0, 1] * c01 + r[0, 2] * c02
            inv = 0.5 / det  # the inverse-transpose is the cofactor matrix over the determinant
            r[0, 0], r[0, 1], r[0, 2] = 0.5 * r[0, 0] + inv * c00, 0.5 * r[0, 1] + inv * c01, 0.5 * r[0, 2] + inv * c02
            r[1, 0], r[1, 1], r[1, 2] = 0.5 * r[1, 0] + inv * c10, 0.5 * r[1, 1] + inv * c11, 0.5 * r[1, 2] + inv * c12
            r[2, 0], r[2, 1], r[2, 2] = 0.5 * r[2, 0] + inv * c20, 0.5 * r[2, 1] + inv * c21, 0.5 * r[2, 2] + inv * c22
        for i in range(3):  # S = R^T A
            for c in range(3):
                scale[j, 3 * i + c] = r[0, i] * a[0, c] + r[1, i] * a[1, c] + r[2, i] * a[2, c]
        trace = r[0, 0] + r[1, 1] + r[2, 2]  # the rotation as a quaternion (x y z w), robustly
        if trace > 0.0:
            s = np.sqrt(trace + 1.0) * 2.0
            w, x, y, z = 0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s
        elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
            s = np.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2]) * 2.0
            w, x, y, z = (r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s
        elif r[1, 1] > r[2, 2]:
            s = np.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2]) * 2.0
            w, x, y, z = (r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s
        else:
            s = np.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1]) * 2.0
            w, x, y, z = (r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s
        tx, ty, tz = skin[j, 3], skin[j, 7], skin[j, 11]
        dq[j, 0], dq[j, 1], dq[j, 2], dq[j, 3] = x, y, z, w
        # dual = 1/2 (t, 0) ⊗ q
        dq[j, 4] = 0.5 * (tx * w + ty * z - tz * y)
        dq[j, 5] = 0.5 * (-tx * z + ty * w + tz * x)
        dq[j, 6] = 0.5 * (tx * y - ty * x + tz * w)
        dq[j, 7] = -0.5 * (tx * x + ty * y + tz * z)


def _dual_quaternion_blend(dq, scale, joints, weights, bind, blend, mix, out):  # pragma: no cover - compiled
    """Dual-quaternion skinning per GPU vertex (see :mod:`engine.skinning.dual_quaternion`): ``out`` gets the
    result, or with ``mix`` the linear result already in ``out`` moves towards it by ``blend[g]``."""
    one, two = np.float32(1.0), np.float32(2.0)  # float32 constants keep the arithmetic in float32
    for g in prange(bind.shape[0]):
        beta = blend[g] if mix else one
        if beta <= 0.0:
            continue
        ref = joints[g, 0]
        r0, r1, r2, r3 = dq[ref, 0], dq[ref, 1], dq[ref, 2], dq[ref, 3]
        b0 = b1 = b2 = b3 = b4 = b5 = b6 = b7 = np.float32(0.0)
        s0 = s1 = s2 = s3 = s4 = s5 = s6 = s7 = s8 = np.float32(0.0)
        for k in range(joints.shape[1]):
            w = weights[g, k]
            if w == 0.0:
                continue
            q, m = dq[joints[g, k]], scale[joints[g, k]]
            s0 += w * m[0]
            s1 += w * m[1]
            s2 += w * m[2]
            s3 += w * m[3]
            s4 += w * m[4]
            s5 += w * m[5]
            s6 += w * m[6]
            s7 += w * m[7]
            s8 += w * m[8]
            if q[0] * r0 + q[1] * r1 + q[2] * r2 + q[3] * r3 < 0.0:
                w = -w  # the other hemisphere: the same rotation, the short way round
            b0 += w * q[0]
            b1 += w * q[1]
            b2 += w * q[2]
            b3 += w * q[3]
            b4 += w * q[4]
            b5 += w * q[5]
            b6 += w * q[6]
            b7 += w * q[7]
        inv = one / np.sqrt(b0 * b0 + b1 * b1 + b2 * b2 + b3 * b3)
        rx, ry, rz, rw = b0 * inv, b1 * inv, b2 * inv, b3 * inv
        dx, dy, dz, dw = b4 * inv, b5 * inv, b6 * inv, b7 * inv
        tx = two * (rw * dx - dw * rx + ry * dz - rz * dy)  # t = 2 dual ⊗ conj(real)
        ty = two * (rw * dy - dw * ry + rz * dx - rx * dz)
        tz = two * (rw * dz - dw * rz + rx * dy - ry * dx)
        x, y, z = bind[g, 0], bind[g, 1], bind[g, 2]
        x, y, z = s0 * x + s1 * y + s2 * z, s3 * x + s4 * y + s5 * z, s6 * x + s7 * y + s8 * z  # phase 1
        cx, cy, cz = ry * z - rz * y + rw * x, rz * x - rx * z + rw * y, rx * y - ry * x + rw * z
        px = x + two * (ry * cz - rz * cy) + tx
        py = y + two * (rz * cx - rx * cz) + ty
        pz = z + two * (rx * cy - ry * cx) + tz
        x, y, z = bind[g, 3], bind[g, 4], bind[g, 5]
        cx, cy, cz = ry * z - rz * y + rw * x, rz * x - rx * z + rw * y, rx * y - ry * x + rw * z
        nx = x + two * (ry * cz - rz * cy)
        ny = y + two * (rz * cx - rx * cz)
        nz = z + two * (rx * cy - ry * cx)
        if beta < one:
            a = one - beta
            px, py, pz = a * out[g, 0] + beta * px, a * out[g, 1] + beta * py, a * out[g, 2] + beta * pz
            nx, ny, nz = a * out[g, 3] + beta * nx, a * out[g, 4] + beta * ny, a * out[g, 5] + beta * nz
        length = np.sqrt(nx * nx + ny * ny + nz * nz)
        if length > 0.0:
            nx, ny, nz = nx / length, ny / length, nz / length
        out[g, 0], out[g, 1], out[g, 2] = px, py, pz
        out[g, 3], out[g, 4], out[g, 5] = nx, ny, nz


dual_quaternion_blend_serial = njit(cache=True, fastmath=True)(_dual_quaternion_blend)
dual_quaternion_blend_parallel = njit(cache=True, fastmath=True, parallel=True)(_dual_quaternion_blend)


def dual_quaternion_blend(dq, scale, joints, weights, bind, blend, mix, out) -> None:
    """The dual-quaternion palette blend, on every core for large meshes (see :data:`PARALLEL_FROM`)."""
    kernel = dual_quaternion_blend_parallel if len(bind) >= PARALLEL_FROM else dual_quaternion_blend_serial
    kernel(dq, scale, joints, weights, bind, blend, bool(mix), out)
