"""The look-at turn, compiled (numba): the neck and head turned toward a target, within limits, by a weight.

:meth:`LookAt.update <engine.animation.look_at.LookAt.update>` calls :func:`look_turn` (so a looker alone and a
looker in the look system turn alike); it is the numpy reference's steps (``orthonormal``, ``rotation_between``,
``slerp``, ``quat_to_matrix``, ``matrix_to_quat`` of :mod:`engine.animation.ik` and :mod:`engine.maths`) one joint
at a time, which the tests compare it with. Written in scalars and small loops: numba compiles those in a fraction
of the time numpy's array functions take it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

EPSILON = 1e-9  # (engine.animation.ik.EPSILON)


@njit(cache=True)
def orthonormal3(m, out):
    """The rotation part of a 3x3 matrix that may carry a uniform scale, into ``out``."""
    det = m[0, 0] * (m[1, 1] * m[2, 2] - m[1, 2] * m[2, 1]) - m[0, 1] * (m[1, 0] * m[2, 2] - m[1, 2] * m[2, 0]) \
        + m[0, 2] * (m[1, 0] * m[2, 1] - m[1, 1] * m[2, 0])
    k = np.cbrt(max(abs(det), EPSILON))
    for r in range(3):
        for c in range(3):
            out[r, c] = m[r, c] / k


@njit(cache=True)
def product(a, b, out, transpose_a=False):
    """``out = a @ b`` (or ``a.T @ b``) for 3x3 matrices."""
    for r in range(3):
        for c in range(3):
            if transpose_a:
                out[r, c] = a[0, r] * b[0, c] + a[1, r] * b[1, c] + a[2, r] * b[2, c]
            else:
                out[r, c] = a[r, 0] * b[0, c] + a[r, 1] * b[1, c] + a[r, 2] * b[2, c]


@njit(cache=True)
def normalised(x, y, z, w):
    size = max(math.sqrt(x * x + y * y + z * z + w * w), EPSILON)
    return x / size, y / size, z / size, w / size


@njit(cache=True)
def rotation_between(ax, ay, az, bx, by, bz):
    """The shortest-arc unit quaternion (x, y, z, w) turning direction ``a`` onto ``b``."""
    na, nb = max(math.sqrt(ax * ax + ay * ay + az * az), EPSILON), max(math.sqrt(bx * bx + by * by + bz * bz), EPSILON)
    ax, ay, az, bx, by, bz = ax / na, ay / na, az / na, bx / nb, by / nb, bz / nb
    dot = ax * bx + ay * by + az * bz
    if 1.0 + dot < 1e-9:  # half a turn: about any axis perpendicular to a
        ox, oy, oz = (1.0, 0.0, 0.0) if abs(ax) < 0.9 else (0.0, 1.0, 0.0)
        cx, cy, cz = ay * oz - az * oy, az * ox - ax * oz, ax * oy - ay * ox
        size = max(math.sqrt(cx * cx + cy * cy + cz * cz), EPSILON)
        return normalised(cx / size, cy / size, cz / size, 0.0)
    return normalised(ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx, 1.0 + dot)


@njit(cache=True)
def slerp_from_identity(x, y, z, w, t):
    """``slerp((0, 0, 0, 1), q, t)``: the shortest arc, ``t`` of the way."""
    dot = w
    if dot < 0:
        x, y, z, w, dot = -x, -y, -z, -w, -dot
    theta = math.acos(min(max(dot, -1.0), 1.0))
    sin_theta = math.sin(theta)
    if sin_theta < 1e-6:
        wa, wb = 1 - t, t
    else:
        wa, wb = math.sin((1 - t) * theta) / sin_theta, math.sin(t * theta) / sin_theta
    qx, qy, qz, qw = wb * x, wb * y, wb * z, wa + wb * w
    size = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    return qx / size, qy / size, qz / size, qw / size


@njit(cache=True)
def quat_matrix(x, y, z, w, m):
    size = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / size, y / size, z / size, w / size
    m[0, 0], m[0, 1], m[0, 2] = 1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)
    m[1, 0], m[1, 1], m[1, 2] = 2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)
    m[2, 0], m[2, 1], m[2, 2] = 2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)


@njit(cache=True)
def matrix_quat(m, out):
    """The unit quaternion (w >= 0) of a rotation matrix: of the four candidates, the one of the largest component."""
    t0, t1 = 1 + m[0, 0] - m[1, 1] - m[2, 2], 1 - m[0, 0] + m[1, 1] - m[2, 2]
    t2, t3 = 1 - m[0, 0] - m[1, 1] + m[2, 2], 1 + m[0, 0] + m[1, 1] + m[2, 2]
    best, top = 0, t0
    for k, t in ((1, t1), (2, t2), (3, t3)):
        if t > top:
            best, top = k, t
    if best == 0:
        q = (t0, m[0, 1] + m[1, 0], m[0, 2] + m[2, 0], m[2, 1] - m[1, 2])
    elif best == 1:
        q = (m[0, 1] + m[1, 0], t1, m[1, 2] + m[2, 1], m[0, 2] - m[2, 0])
    elif best == 2:
        q = (m[0, 2] + m[2, 0], m[1, 2] + m[2, 1], t2, m[1, 0] - m[0, 1])
    else:
        q = (m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1], t3)
    size = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    sign = -1.0 if q[3] / size < 0 else 1.0
    for c in range(4):
        out[c] = sign * q[c] / size


@njit(cache=True)
def clamped(dx, dy, dz, fx, fz, yaw_limit, pitch_limit):
    """``d`` within the yaw and pitch limits (degrees) about the body's facing ``(fx, 0, fz)`` (unit)."""
    rx, rz = fz, -fx
    ahead, side = dx * fx + dz * fz, dx * rx + dz * rz
    flat = math.hypot(ahead, side)
    yaw = math.radians(min(max(math.degrees(math.atan2(side, ahead)), -yaw_limit), yaw_limit))
    pitch = math.radians(min(max(math.degrees(math.atan2(dy, flat)), -pitch_limit), pitch_limit))
    cy, sy, cp = math.cos(yaw), math.sin(yaw), math.cos(pitch)
    return (fx * cy + rx * sy) * cp, math.sin(pitch), (fz * cy + rz * sy) * cp


@njit(cache=True)
def look_turn(world, root, parents, joints, shares, forward, target, has_target, weight, yaw_limit, pitch_limit,
              rotations):
    """The new local rotations (into ``rotations``, one row per joint of ``joints``, neck first, head last) that turn
    the head's look (``forward`` in the head's frame) toward ``target`` (or straight on), clamped about the body's
    facing, by ``weight``, each joint taking ``shares`` of the turn in world space."""
    n = len(joints)
    head = joints[n - 1]
    turned, new = np.empty((n, 3, 3)), np.empty((n, 3, 3))
    spin, frame, local = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    for q in range(n):
        orthonormal3(world[joints[q]], turned[q])
    h = turned[n - 1]
    look = [h[r, 0] * forward[0] + h[r, 1] * forward[1] + h[r, 2] * forward[2] for r in range(3)]
    px, py, pz = world[head, 0, 3], world[head, 1, 3], world[head, 2, 3]
    if has_target:
        ax, ay, az = target[0], target[1], target[2]
    else:
        ax, ay, az = px + look[0] * 100.0, py + look[1] * 100.0, pz + look[2] * 100.0
    fx, fz = root[0, 2], root[2, 2]
    size = max(math.sqrt(fx * fx + fz * fz), 1e-9)
    wx, wy, wz = clamped(ax - px, ay - py, az - pz, fx / size, fz / size, yaw_limit, pitch_limit)
    tx, ty, tz, tw = rotation_between(look[0], look[1], look[2], wx, wy, wz)
    tx, ty, tz, tw = slerp_from_identity(tx, ty, tz, tw, weight)
    for q in range(n):
        sx, sy, sz, sw = slerp_from_identity(tx, ty, tz, tw, shares[q])
        quat_matrix(sx, sy, sz, sw, spin)
        product(spin, turned[q], new[q])
    for q in range(n):
        parent = parents[joints[q]]
        above = -1
        for p in range(n):
            if joints[p] == parent:
                above = p
        if above >= 0:
            frame[:] = new[above]
        elif parent >= 0:
            orthonormal3(world[parent], frame)
        else:
            orthonormal3(root, frame)
        product(frame, new[q], local, True)
        matrix_quat(local, rotations[q])
