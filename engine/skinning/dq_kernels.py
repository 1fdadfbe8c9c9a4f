"""Compiled dual-quaternion skinning (numba): each joint's dual quaternion, then the per-vertex blend and its use.

The readable numpy reference is :mod:`engine.skinning.dual_quaternion`; the tests compare these kernels with it.
Per vertex the work is split in passes so that the heavy one vectorises:

1. gather: each vertex's influences blended into ``work`` rows 0-7 (the dual quaternion, any length; the palette
   path) or copied there from the tree path's per-vertex sums; rows 8-16 the blended scale/shear (unless rigid);
2. apply (vectorised over vertices, one component per row): scale the bind position (rows 23-25), then
   normalise, rotate and translate it and rotate the bind normal, into rows 17-22;
3. write the interleaved vertex array, moving the linear result already there by ``blend`` when mixing.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from engine.skinning.kernels import PARALLEL_FROM

WORK_ROWS = 26  # 8 dual quaternion + 9 scale/shear + 6 result + 3 scaled position, by vertex


@njit(cache=True, fastmath=True)
def dual_quaternion_palette(skin, dq, scale):  # pragma: no cover - compiled
    """Per joint (rows of the palette ``skin`` (J+1,12)): its unit dual quaternion (8) and scale/shear matrix (three
    rows of four), ``M = [R | t] · S`` with R from the polar decomposition (Newton's iteration) of the 3x3 part.
    Returns whether every joint is rigid (its scale matrix the identity, to 1e-6)."""
    a = np.empty((3, 3))
    r = np.empty((3, 3))
    rigid = True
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
        rigid = rigid and iterations == 0 and abs(uniform - 1.0) <= 1e-6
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
                scale[j, 4 * i + c] = r[0, i] * a[0, c] + r[1, i] * a[1, c] + r[2, i] * a[2, c]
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
    return rigid



@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def _apply_and_write(work, rigid, bind, blend, mix, out):  # pragma: no cover - compiled
    """Passes 2 and 3 (see the module): ``work`` (26,G) rows 0-16 the blended dual quaternions ``(r, d)`` and
    scale/shear rows, ``bind`` (6,G) the bind positions and normals by component; ``out`` (G,8) gets the result.

    Normalising by ``|r|`` is folded into one division by ``|r|²``: the rotation matrix ``|r|² R`` and the
    translation ``|r|² t = 2 d r*`` are quadratic in ``(r, d)``, so no square root comes before they are applied."""
    one, two, tiny = np.float32(1.0), np.float32(2.0), np.float32(1e-30)  # float32 constants: float32 arithmetic
    b0, b1, b2, b3, b4, b5, b6, b7 = work[0], work[1], work[2], work[3], work[4], work[5], work[6], work[7]
    s0, s1, s2, s3, s4, s5, s6, s7, s8 = work[8], work[9], work[10], work[11], work[12], work[13], work[14], \
        work[15], work[16]
    o0, o1, o2, o3, o4, o5 = work[17], work[18], work[19], work[20], work[21], work[22]
    p0, p1, p2, n0, n1, n2 = bind[0], bind[1], bind[2], bind[3], bind[4], bind[5]
    if not rigid:  # phase 1, the blended scale/shear, in a loop of its own (a branch in the next stops it vectorising)
        x0, x1, x2 = work[23], work[24], work[25]
        for g in prange(bind.shape[1]):
            px, py, pz = p0[g], p1[g], p2[g]
            x0[g] = s0[g] * px + s1[g] * py + s2[g] * pz
            x1[g] = s3[g] * px + s4[g] * py + s5[g] * pz
            x2[g] = s6[g] * px + s7[g] * py + s8[g] * pz
        p0, p1, p2 = x0, x1, x2
    for g in prange(bind.shape[1]):  # pass 2
        x, y, z, w = b0[g], b1[g], b2[g], b3[g]
        dx, dy, dz, dw = b4[g], b5[g], b6[g], b7[g]
        inv = one / (x * x + y * y + z * z + w * w)
        xx, yy, zz, ww = x * x, y * y, z * z, w * w
        xy, xz, yz, xw, yw, zw = two * x * y, two * x * z, two * y * z, two * x * w, two * y * w, two * z * w
        m0, m1, m2 = ww + xx - yy - zz, xy - zw, xz + yw  # |r|² R, row by row
        m3, m4, m5 = xy + zw, ww - xx + yy - zz, yz - xw
        m6, m7, m8 = xz - yw, yz + xw, ww - xx - yy + zz
        tx = two * (w * dx - dw * x + y * dz - z * dy)  # |r|² t = 2 d ⊗ conj(r)
        ty = two * (w * dy - dw * y + z * dx - x * dz)
        tz = two * (w * dz - dw * z + x * dy - y * dx)
        px, py, pz = p0[g], p1[g], p2[g]
        o0[g] = (m0 * px + m1 * py + m2 * pz + tx) * inv
        o1[g] = (m3 * px + m4 * py + m5 * pz + ty) * inv
        o2[g] = (m6 * px + m7 * py + m8 * pz + tz) * inv
        qx, qy, qz = n0[g], n1[g], n2[g]
        nx, ny, nz = m0 * qx + m1 * qy + m2 * qz, m3 * qx + m4 * qy + m5 * qz, m6 * qx + m7 * qy + m8 * qz
        length = one / np.sqrt(max(nx * nx + ny * ny + nz * nz, tiny))  # a zero normal (an unused v) stays zero
        o3[g], o4[g], o5[g] = nx * length, ny * length, nz * length
    for g in prange(bind.shape[1]):  # pass 3
        beta = blend[g] if mix else one
        if beta <= 0.0:
            continue
        if beta >= one:
            out[g, 0], out[g, 1], out[g, 2], out[g, 3], out[g, 4], out[g, 5] = o0[g], o1[g], o2[g], o3[g], o4[g], o5[g]
            continue
        a = one - beta
        out[g, 0], out[g, 1], out[g, 2] = a * out[g, 0] + beta * o0[g], a * out[g, 1] + beta * o1[g], \
            a * out[g, 2] + beta * o2[g]
        nx, ny, nz = a * out[g, 3] + beta * o3[g], a * out[g, 4] + beta * o4[g], a * out[g, 5] + beta * o5[g]
        length = np.sqrt(nx * nx + ny * ny + nz * nz)
        if length > 0.0:
            nx, ny, nz = nx / length, ny / length, nz / length
        out[g, 3], out[g, 4], out[g, 5] = nx, ny, nz


def _dual_quaternion_blend(dq, scale, rigid, joints, weights, bind, blend, mix, work, out):  # pragma: no cover
    """Dual-quaternion skinning per GPU vertex over the palette (pass 1 gathers each vertex's influences, each
    joint's quaternion flipped into the hemisphere of the vertex's heaviest): ``out`` (G,8) gets the result, or with
    ``mix`` the linear result already in ``out`` moves towards it by ``blend[g]``. ``rigid``: no joint scales
    (every scale matrix is the identity), so there is no phase 1 to blend."""
    one, zero = np.float32(1.0), np.float32(0.0)
    for g in prange(bind.shape[1]):
        if mix and blend[g] <= 0.0:  # linear only: a unit quaternion keeps pass 2 finite
            work[0, g], work[1, g], work[2, g], work[3, g] = zero, zero, zero, one
            work[4, g], work[5, g], work[6, g], work[7, g] = zero, zero, zero, zero
            continue
        ref = joints[g, 0]
        r0, r1, r2, r3 = dq[ref, 0], dq[ref, 1], dq[ref, 2], dq[ref, 3]
        c0 = c1 = c2 = c3 = c4 = c5 = c6 = c7 = zero
        t0 = t1 = t2 = t3 = t4 = t5 = t6 = t7 = t8 = zero
        for k in range(joints.shape[1]):
            w = weights[g, k]
            if w == 0.0:
                continue
            j = joints[g, k]
            if not rigid:
                m = scale[j]  # three rows of four
                t0 += w * m[0]
                t1 += w * m[1]
                t2 += w * m[2]
                t3 += w * m[4]
                t4 += w * m[5]
                t5 += w * m[6]
                t6 += w * m[8]
                t7 += w * m[9]
                t8 += w * m[10]
            q = dq[j]
            if q[0] * r0 + q[1] * r1 + q[2] * r2 + q[3] * r3 < 0.0:
                w = -w  # the other hemisphere: the same rotation, the short way round
            c0 += w * q[0]
            c1 += w * q[1]
            c2 += w * q[2]
            c3 += w * q[3]
            c4 += w * q[4]
            c5 += w * q[5]
            c6 += w * q[6]
            c7 += w * q[7]
        work[0, g], work[1, g], work[2, g], work[3, g], work[4, g], work[5, g], work[6, g], work[7, g] = \
            c0, c1, c2, c3, c4, c5, c6, c7
        if not rigid:
            work[8, g], work[9, g], work[10, g], work[11, g], work[12, g] = t0, t1, t2, t3, t4
            work[13, g], work[14, g], work[15, g], work[16, g] = t5, t6, t7, t8
    _apply_and_write(work, rigid, bind, blend, mix, out)


dual_quaternion_blend_serial = njit(cache=True, fastmath=True, error_model="numpy")(_dual_quaternion_blend)
dual_quaternion_blend_parallel = njit(cache=True, fastmath=True, error_model="numpy", parallel=True)(
    _dual_quaternion_blend)


def dual_quaternion_blend(dq, scale, rigid, joints, weights, bind, blend, mix, work, out) -> None:
    """The dual-quaternion palette blend, on every core for large meshes (see :data:`PARALLEL_FROM`). ``bind`` is
    (6,G) by component, ``work`` (26,G) scratch."""
    kernel = dual_quaternion_blend_parallel if bind.shape[1] >= PARALLEL_FROM else dual_quaternion_blend_serial
    kernel(dq, scale, bool(rigid), joints, weights, bind, blend, bool(mix), work, out)


def _apply_dual_quaternions(real_dual, scale, rigid, bind, blend, mix, work, out):  # pragma: no cover - compiled
    """The tree path's last step: each vertex's sum of its joints' terms ``w s q̂_j`` in ``real_dual`` (G,8) and,
    unless ``rigid``, ``w S_j`` in ``scale`` (G,12: three rows of four), normalised and applied as the palette blend
    does (passes 2 and 3)."""
    for g in prange(bind.shape[1]):
        for c in range(8):
            work[c, g] = real_dual[g, c]
        if not rigid:
            for r in range(3):
                for c in range(3):
                    work[8 + 3 * r + c, g] = scale[g, 4 * r + c]
    _apply_and_write(work, rigid, bind, blend, mix, out)


apply_dual_quaternions_serial = njit(cache=True, fastmath=True, error_model="numpy")(_apply_dual_quaternions)
apply_dual_quaternions_parallel = njit(cache=True, fastmath=True, error_model="numpy", parallel=True)(
    _apply_dual_quaternions)


def apply_dual_quaternions(real_dual, scale, rigid, bind, blend, mix, work, out) -> None:
    """The tree path's dual-quaternion step, on every core for large meshes (see :data:`PARALLEL_FROM`)."""
    kernel = apply_dual_quaternions_parallel if bind.shape[1] >= PARALLEL_FROM else apply_dual_quaternions_serial
    kernel(real_dual, scale, bool(rigid), bind, blend, bool(mix), work, out)
