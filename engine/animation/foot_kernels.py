"""Foot placement's two steps, compiled (numba): a leg's two-bone solve and a planted foot's turn to the slope.

:class:`~engine.animation.foot_ik.FootIK` calls them (alone or in the foot system, alike). They are the numpy
reference's steps (:func:`~engine.animation.ik.two_bone_rotations` and :func:`~engine.animation.ik.chain_locals`,
and the turn of ``FootIK``'s slope) written in scalars for one chain at a time, as :mod:`engine.animation.look_kernels`
is for the looks; the tests compare them with the numpy steps.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from engine.animation.look_kernels import EPSILON, matrix_quat, orthonormal3, product, quat_matrix, rotation_between


@njit(cache=True)
def _unit3(x, y, z):
    size = max(math.sqrt(x * x + y * y + z * z), EPSILON)
    return x / size, y / size, z / size


@njit(cache=True)
def _apply(m, x, y, z):
    """``m @ (x, y, z)`` for a 3x3 matrix."""
    return (m[0, 0] * x + m[0, 1] * y + m[0, 2] * z, m[1, 0] * x + m[1, 1] * y + m[1, 2] * z,
            m[2, 0] * x + m[2, 1] * y + m[2, 2] * z)


@njit(cache=True)
def two_bone_chain(world, parents, a, b, c, target, pole, root, out):  # pragma: no cover - compiled
    """Into ``out`` (3,4): the local rotations of chain (``a``, ``b``, ``c``) that put ``c`` at ``target``, the middle
    bending towards ``pole`` (world cm), the tip keeping its world orientation; ``world`` (J,4,4) the pose's world
    matrices before, ``root`` (4,4) the character's (the frame of a root joint's parent)."""
    r0, r1, r2 = world[a, 0, 3], world[a, 1, 3], world[a, 2, 3]
    m0, m1, m2 = world[b, 0, 3], world[b, 1, 3], world[b, 2, 3]
    t0, t1, t2 = world[c, 0, 3], world[c, 1, 3], world[c, 2, 3]
    upper = math.sqrt((m0 - r0) ** 2 + (m1 - r1) ** 2 + (m2 - r2) ** 2)
    lower = math.sqrt((t0 - m0) ** 2 + (t1 - m1) ** 2 + (t2 - m2) ** 2)
    g0, g1, g2 = target[0] - r0, target[1] - r1, target[2] - r2
    reach = min(max(math.sqrt(g0 * g0 + g1 * g1 + g2 * g2), abs(upper - lower) + 1e-9), upper + lower - 1e-9)
    a0, a1, a2 = _unit3(g0, g1, g2)
    cos_a = min(max((upper ** 2 + reach ** 2 - lower ** 2) / (2 * max(upper * reach, EPSILON)), -1.0), 1.0)
    s0, s1, s2 = pole[0] - r0, pole[1] - r1, pole[2] - r2
    along = s0 * a0 + s1 * a1 + s2 * a2
    s0, s1, s2 = s0 - along * a0, s1 - along * a1, s2 - along * a2
    if math.sqrt(s0 * s0 + s1 * s1 + s2 * s2) < 1e-6:  # no usable pole: the current bend
        s0, s1, s2 = m0 - r0, m1 - r1, m2 - r2
        along = s0 * a0 + s1 * a1 + s2 * a2
        s0, s1, s2 = s0 - along * a0, s1 - along * a1, s2 - along * a2
    s0, s1, s2 = _unit3(s0, s1, s2)
    sin_a = math.sqrt(1 - cos_a ** 2)
    n0 = r0 + upper * (cos_a * a0 + sin_a * s0)
    n1 = r1 + upper * (cos_a * a1 + sin_a * s1)
    n2 = r2 + upper * (cos_a * a2 + sin_a * s2)
    turn_root, turn_middle = np.empty((3, 3)), np.empty((3, 3))
    x, y, z, w = rotation_between(m0 - r0, m1 - r1, m2 - r2, n0 - r0, n1 - r1, n2 - r2)
    quat_matrix(x, y, z, w, turn_root)
    v0, v1, v2 = _apply(turn_root, t0 - m0, t1 - m1, t2 - m2)
    moved0, moved1, moved2 = n0 + v0, n1 + v1, n2 + v2
    e0, e1, e2 = r0 + reach * a0, r1 + reach * a1, r2 + reach * a2
    x, y, z, w = rotation_between(moved0 - n0, moved1 - n1, moved2 - n2, e0 - n0, e1 - n1, e2 - n2)
    quat_matrix(x, y, z, w, turn_middle)
    both = np.empty((3, 3))
    product(turn_middle, turn_root, both)
    r_root, r_middle = np.empty((3, 3)), np.empty((3, 3))
    product(turn_root, world[a, :3, :3], r_root)
    product(both, world[b, :3, :3], r_middle)
    parent = parents[a]
    frames = (np.ascontiguousarray(world[parent, :3, :3]) if parent >= 0 else np.ascontiguousarray(root[:3, :3]),
              r_root, r_middle)
    rotations = (r_root, r_middle, np.ascontiguousarray(world[c, :3, :3]))
    above, below, local = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    for k in range(3):
        orthonormal3(frames[k], above)
        orthonormal3(rotations[k], below)
        product(above, below, local, True)
        matrix_quat(local, out[k])


@njit(cache=True)
def ground_turn(world, parents, root, ankle, normal, angle, out):  # pragma: no cover - compiled
    """Into ``out`` (4,): the ankle's local rotation that turns its foot by ``angle`` degrees about the axis taking
    straight up to the ground's ``normal`` (the foot keeps the rest of its world orientation)."""
    tx, ty, tz, _ = rotation_between(0.0, 1.0, 0.0, normal[0], normal[1], normal[2])
    size = max(math.sqrt(tx * tx + ty * ty + tz * tz), EPSILON)
    half = math.radians(angle) / 2.0
    s = math.sin(half)
    tilt = np.empty((3, 3))
    quat_matrix(tx / size * s, ty / size * s, tz / size * s, math.cos(half), tilt)
    parent = parents[ankle]
    above, foot, turned, local = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    orthonormal3(np.ascontiguousarray(world[parent, :3, :3]) if parent >= 0 else np.ascontiguousarray(root[:3, :3]),
                 above)
    orthonormal3(np.ascontiguousarray(world[ankle, :3, :3]), foot)
    product(tilt, foot, turned)
    product(above, turned, local, True)
    matrix_quat(local, out)
