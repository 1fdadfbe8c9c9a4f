"""The look-at turn, compiled (numba): the neck and head turned toward a target, within limits, by a weight.

:meth:`LookAt.update <engine.animation.look_at.LookAt.update>` calls :func:`look_turn` (so a looker alone and a
looker in the look system turn alike); it is the numpy reference's steps (``orthonormal``, ``rotation_between``,
``slerp``, ``quat_to_matrix``, ``matrix_to_quat`` of :mod:`engine.animation.ik` and :mod:`engine.maths`) one joint
at a time, which the tests compare it with.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

EPSILON = 1e-9  # (engine.animation.ik.EPSILON)


@njit(cache=True)
def orthonormal3(m):
    """The rotation part of a 3x3 matrix that may carry a uniform scale."""
    det = m[0, 0] * (m[1, 1] * m[2, 2] - m[1, 2] * m[2, 1]) - m[0, 1] * (m[1, 0] * m[2, 2] - m[1, 2] * m[2, 0]) \
        + m[0, 2] * (m[1, 0] * m[2, 1] - m[1, 1] * m[2, 0])
    return m / np.cbrt(max(abs(det), EPSILON))


@njit(cache=True)
def _unit(v):
    return v / max(math.sqrt(np.sum(v * v)), EPSILON)


@njit(cache=True)
def rotation_between(a, b):
    """The shortest-arc unit quaternion (x, y, z, w) turning direction ``a`` onto ``b``."""
    a, b = _unit(a), _unit(b)
    cross = np.cross(a, b)
    dot = np.sum(a * b)
    q = np.array([cross[0], cross[1], cross[2], 1.0 + dot])
    if 1.0 + dot < 1e-9:  # half a turn: about any axis perpendicular to a
        other = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        axis = _unit(np.cross(a, other))
        q = np.array([axis[0], axis[1], axis[2], 0.0])
    return _unit(q)


@njit(cache=True)
def slerp_from_identity(b, t):
    """``slerp((0, 0, 0, 1), b, t)``: the shortest arc, ``t`` of the way."""
    a = np.array([0.0, 0.0, 0.0, 1.0])
    dot = np.sum(a * b)
    if dot < 0:
        b, dot = -b, -dot
    theta = math.acos(min(max(dot, -1.0), 1.0))
    sin_theta = math.sin(theta)
    if sin_theta < 1e-6:
        wa, wb = 1 - t, t
    else:
        wa, wb = math.sin((1 - t) * theta) / sin_theta, math.sin(t * theta) / sin_theta
    q = wa * a + wb * b
    return q / math.sqrt(np.sum(q * q))


@njit(cache=True)
def quat_matrix(q):
    q = q / math.sqrt(np.sum(q * q))
    x, y, z, w = q[0], q[1], q[2], q[3]
    m = np.empty((3, 3))
    m[0, 0], m[0, 1], m[0, 2] = 1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)
    m[1, 0], m[1, 1], m[1, 2] = 2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)
    m[2, 0], m[2, 1], m[2, 2] = 2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)
    return m


@njit(cache=True)
def matrix_quat(m):
    """The unit quaternion (w >= 0) of a rotation matrix: of the four candidates, the one of the largest component."""
    t = np.array([1 + m[0, 0] - m[1, 1] - m[2, 2], 1 - m[0, 0] + m[1, 1] - m[2, 2], 1 - m[0, 0] - m[1, 1] + m[2, 2],
                  1 + m[0, 0] + m[1, 1] + m[2, 2]])
    best = int(np.argmax(t))
    if best == 0:
        q = np.array([t[0], m[0, 1] + m[1, 0], m[0, 2] + m[2, 0], m[2, 1] - m[1, 2]])
    elif best == 1:
        q = np.array([m[0, 1] + m[1, 0], t[1], m[1, 2] + m[2, 1], m[0, 2] - m[2, 0]])
    elif best == 2:
        q = np.array([m[0, 2] + m[2, 0], m[1, 2] + m[2, 1], t[2], m[1, 0] - m[0, 1]])
    else:
        q = np.array([m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1], t[3]])
    q = q / math.sqrt(np.sum(q * q))
    return -q if q[3] < 0 else q


@njit(cache=True)
def clamped(direction, facing, yaw_limit, pitch_limit):
    """``direction`` within the yaw and pitch limits (degrees) about the body's ``facing`` (unit, horizontal)."""
    right = np.array([facing[2], 0.0, -facing[0]])
    ahead, side = np.sum(direction * facing), np.sum(direction * right)
    flat = math.hypot(ahead, side)
    yaw = np.radians(min(max(np.degrees(math.atan2(side, ahead)), -yaw_limit), yaw_limit))
    pitch = np.radians(min(max(np.degrees(math.atan2(direction[1], flat)), -pitch_limit), pitch_limit))
    out = (facing * math.cos(yaw) + right * math.sin(yaw)) * math.cos(pitch)
    out[1] += math.sin(pitch)
    return out


@njit(cache=True)
def look_turn(world, root, parents, joints, shares, forward, target, has_target, weight, yaw_limit, pitch_limit,
              rotations):
    """The new local rotations (into ``rotations``, one row per joint of ``joints``, neck first, head last) that turn
    the head's look (``forward`` in the head's frame) toward ``target`` (or straight on), clamped about the body's
    facing, by ``weight``, each joint taking ``shares`` of the turn in world space."""
    n = len(joints)
    head = joints[n - 1]
    turned = np.empty((n, 3, 3))
    for q in range(n):
        turned[q] = orthonormal3(np.ascontiguousarray(world[joints[q], :3, :3]))
    look = turned[n - 1] @ forward
    place = world[head, :3, 3].copy()
    aim = target if has_target else place + look * 100.0
    facing = np.array([root[0, 2], 0.0, root[2, 2]])
    facing /= max(math.sqrt(np.sum(facing * facing)), 1e-9)
    wanted = clamped(aim - place, facing, yaw_limit, pitch_limit)
    turn = slerp_from_identity(rotation_between(look, wanted), weight)
    new = np.empty((n, 3, 3))
    for q in range(n):
        new[q] = quat_matrix(slerp_from_identity(turn, shares[q])) @ turned[q]
    for q in range(n):
        parent = parents[joints[q]]
        above = -1
        for p in range(n):
            if joints[p] == parent:
                above = p
        if above >= 0:
            frame = new[above]
        elif parent >= 0:
            frame = orthonormal3(np.ascontiguousarray(world[parent, :3, :3]))
        else:
            frame = orthonormal3(np.ascontiguousarray(root[:3, :3]))
        rotations[q] = matrix_quat(frame.T @ new[q])
