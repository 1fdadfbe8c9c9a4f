"""Rotations as Euler triples, quaternions (x, y, z, w) and 3x3 matrices (column vectors).

An Euler triple is always given as (rx, ry, rz), the columns of an HTR file; the order names the
product, as FORMATS.md says: for ``"ZYX"``, ``R = Rz(rz) @ Ry(ry) @ Rx(rx)``. Every function takes
arrays with any leading shape.
"""

from __future__ import annotations

import math

import numpy as np

ROTATION_ORDERS = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")
"""The six Euler orders; order ``ABC`` means ``R_A · R_B · R_C`` (column vectors), as the HTR files use them."""
_AXIS = {"X": 0, "Y": 1, "Z": 2}


def _check_order(order: str) -> tuple[int, int, int]:
    order = order.upper()
    if order not in ROTATION_ORDERS:
        raise ValueError(f"unknown rotation order {order!r}; expected one of {', '.join(ROTATION_ORDERS)}")
    return tuple(_AXIS[c] for c in order)  # type: ignore[return-value]


def axis_matrix(axis: int, angle: np.ndarray) -> np.ndarray:
    """Rotation matrices about one coordinate axis (0, 1, 2) by ``angle`` radians."""
    angle = np.asarray(angle, dtype=np.float64)
    c, s = np.cos(angle), np.sin(angle)
    m = np.zeros(angle.shape + (3, 3))
    i, j = (axis + 1) % 3, (axis + 2) % 3
    m[..., axis, axis] = 1.0
    m[..., i, i] = c
    m[..., j, j] = c
    m[..., i, j] = -s
    m[..., j, i] = s
    return m


def axis_quat(axis: int, angle: np.ndarray) -> np.ndarray:
    """Quaternions (x, y, z, w) for a rotation about one coordinate axis by ``angle`` radians."""
    angle = np.asarray(angle, dtype=np.float64)
    q = np.zeros(angle.shape + (4,))
    q[..., axis] = np.sin(angle / 2)
    q[..., 3] = np.cos(angle / 2)
    return q


def _radians(angles: np.ndarray, degrees: bool) -> np.ndarray:
    angles = np.asarray(angles, dtype=np.float64)
    return np.radians(angles) if degrees else angles


def euler_to_matrix(angles_xyz, order: str = "ZYX", degrees: bool = True) -> np.ndarray:
    """``R_A(a) @ R_B(b) @ R_C(c)`` for the order ``ABC``, angles given as (rx, ry, rz)."""
    axes = _check_order(order)
    a = _radians(angles_xyz, degrees)
    m = axis_matrix(axes[0], a[..., axes[0]])
    for ax in axes[1:]:
        m = m @ axis_matrix(ax, a[..., ax])
    return m


def euler_to_quat(angles_xyz, order: str = "ZYX", degrees: bool = True) -> np.ndarray:
    """The quaternion of :func:`euler_to_matrix`: ``q_A * q_B * q_C``."""
    axes = _check_order(order)
    a = _radians(angles_xyz, degrees)
    q = axis_quat(axes[0], a[..., axes[0]])
    for ax in axes[1:]:
        q = quat_multiply(q, axis_quat(ax, a[..., ax]))
    return q


def matrix_to_euler(m, order: str = "ZYX", degrees: bool = True) -> np.ndarray:
    """(rx, ry, rz) such that :func:`euler_to_matrix` gives back ``m`` (a pure rotation)."""
    i, j, k = _check_order(order)
    m = np.asarray(m, dtype=np.float64)
    sign = 1.0 if (j - i) % 3 == 1 else -1.0  # cyclic orders (XYZ, YZX, ZXY) are even
    sin_b = np.clip(sign * m[..., i, k], -1.0, 1.0)
    b = np.arcsin(sin_b)
    a = np.arctan2(-sign * m[..., j, k], m[..., k, k])
    c = np.arctan2(-sign * m[..., i, j], m[..., i, i])
    locked = np.abs(sin_b) > 1.0 - 1e-9  # gimbal lock: put all of the first and last turn into a
    a = np.where(locked, np.arctan2(sign * m[..., k, j], m[..., j, j]), a)
    c = np.where(locked, 0.0, c)
    out = np.zeros(m.shape[:-2] + (3,))
    out[..., i], out[..., j], out[..., k] = a, b, c
    return np.degrees(out) if degrees else out


def quat_multiply(a, b) -> np.ndarray:
    """Hamilton product ``a * b`` of quaternions (x, y, z, w): apply b first, then a."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ],
        axis=-1,
    )


def quat_to_matrix(q) -> np.ndarray:
    """3x3 rotation matrices of (not necessarily unit) quaternions (x, y, z, w)."""
    q = np.asarray(q, dtype=np.float64)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = np.moveaxis(q, -1, 0)
    m = np.empty(q.shape[:-1] + (3, 3))
    m[..., 0, 0] = 1 - 2 * (y * y + z * z)
    m[..., 0, 1] = 2 * (x * y - z * w)
    m[..., 0, 2] = 2 * (x * z + y * w)
    m[..., 1, 0] = 2 * (x * y + z * w)
    m[..., 1, 1] = 1 - 2 * (x * x + z * z)
    m[..., 1, 2] = 2 * (y * z - x * w)
    m[..., 2, 0] = 2 * (x * z - y * w)
    m[..., 2, 1] = 2 * (y * z + x * w)
    m[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return m


def matrix_to_quat(m) -> np.ndarray:
    """Unit quaternions (x, y, z, w, with w >= 0) of 3x3 rotation matrices."""
    m = np.asarray(m, dtype=np.float64)
    if m.shape == (3, 3):  # one matrix (the IK's, a joint's): the same sum in Python floats, 20x quicker than arrays
        return _one_matrix_to_quat(m.tolist())
    # Each of the four candidates is accurate where its component is large; take the largest.
    t = np.stack(
        [
            1 + m[..., 0, 0] - m[..., 1, 1] - m[..., 2, 2],
            1 - m[..., 0, 0] + m[..., 1, 1] - m[..., 2, 2],
            1 - m[..., 0, 0] - m[..., 1, 1] + m[..., 2, 2],
            1 + m[..., 0, 0] + m[..., 1, 1] + m[..., 2, 2],
        ],
        axis=-1,
    )
    best = np.argmax(t, axis=-1)
    cand = np.empty(m.shape[:-2] + (4, 4))
    # candidate rows: (x, y, z, w) scaled by 4*component
    cand[..., 0, :] = np.stack([t[..., 0], m[..., 0, 1] + m[..., 1, 0], m[..., 0, 2] + m[..., 2, 0],
                                m[..., 2, 1] - m[..., 1, 2]], -1)
    cand[..., 1, :] = np.stack([m[..., 0, 1] + m[..., 1, 0], t[..., 1], m[..., 1, 2] + m[..., 2, 1],
                                m[..., 0, 2] - m[..., 2, 0]], -1)
    cand[..., 2, :] = np.stack([m[..., 0, 2] + m[..., 2, 0], m[..., 1, 2] + m[..., 2, 1], t[..., 2],
                                m[..., 1, 0] - m[..., 0, 1]], -1)
    cand[..., 3, :] = np.stack([m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0],
                                m[..., 1, 0] - m[..., 0, 1], t[..., 3]], -1)
    q = np.take_along_axis(cand, best[..., None, None], axis=-2)[..., 0, :]
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., 3:4] < 0, -q, q)


def _one_matrix_to_quat(m: list) -> np.ndarray:
    """:func:`matrix_to_quat` of one matrix (rows of Python floats): the candidate of the largest component."""
    (a, b, c), (d, e, f), (g, h, i) = m
    t = (1 + a - e - i, 1 - a + e - i, 1 - a - e + i, 1 + a + e + i)
    best = max(range(4), key=t.__getitem__)  # (the first of equal ones, as argmax)
    q = ((t[0], b + d, c + g, h - f), (b + d, t[1], f + h, c - g), (c + g, f + h, t[2], d - b),
         (h - f, c - g, d - b, t[3]))[best]
    size = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    sign = -1.0 if q[3] < 0 else 1.0
    return np.array([sign * x / size for x in q])


def slerp(a, b, t) -> np.ndarray:
    """Spherical interpolation from unit quaternions ``a`` to ``b`` by ``t`` (shortest arc)."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)[..., None]
    dot = np.sum(a * b, axis=-1, keepdims=True)
    b = np.where(dot < 0, -b, b)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    sin_theta = np.sin(theta)
    near = sin_theta < 1e-6
    safe = np.where(near, 1.0, sin_theta)
    wa = np.where(near, 1 - t, np.sin((1 - t) * theta) / safe)
    wb = np.where(near, t, np.sin(t * theta) / safe)
    q = wa * a + wb * b
    return q / np.linalg.norm(q, axis=-1, keepdims=True)
