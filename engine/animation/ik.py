"""Two-bone IK in 3D: a chain (root, middle, tip), a target and a pole hint, solved as rotations.

As three.js's ``CCDIKSolver`` or Unity's Two Bone IK constraint, the solver knows nothing of feet, hands or
editors; retargeting's ``--keep-feet``, foot placement and the editor's IK drag are its callers. It works on
batches (any leading shape, e.g. one chain over every frame of a clip) in plain numpy:

- :func:`two_bone_rotations`: the world-space rotations that take the chain's current joint positions to a
  pose whose tip is at the target (or as near as the bone lengths allow: the chain then points straight at
  it), the middle joint bending towards the pole, bone lengths kept exactly;
- :func:`solve_two_bone`: the same on a :class:`~engine.animation.pose.Pose`, written as local rotations.
"""

from __future__ import annotations

import numpy as np

from engine.maths import matrix_to_quat, quat_multiply, quat_to_matrix

EPSILON = 1e-9


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), EPSILON)


def rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(..., 4) the shortest-arc unit quaternions (x, y, z, w) that turn directions ``a`` onto ``b``."""
    a, b = _unit(a), _unit(b)
    cross = np.cross(a, b)
    dot = np.sum(a * b, axis=-1, keepdims=True)
    q = np.concatenate([cross, 1.0 + dot], axis=-1)
    opposite = (1.0 + dot[..., 0]) < 1e-9  # half a turn: about any axis perpendicular to a
    if opposite.any():
        other = np.where(np.abs(a[..., :1]) < 0.9, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
        axis = _unit(np.cross(a, other))
        q = np.where(opposite[..., None], np.concatenate([axis, np.zeros_like(dot)], axis=-1), q)
    return _unit(q)


def rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Vectors ``v`` (..., 3) turned by unit quaternions ``q`` (..., 4)."""
    return np.einsum("...ij,...j->...i", quat_to_matrix(q), v)


def two_bone_rotations(root: np.ndarray, middle: np.ndarray, tip: np.ndarray, target: np.ndarray,
                       pole: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World-space rotations (``q_root``, ``q_middle``), each (..., 4), that solve the chain.

    ``q_root`` turns the whole chain about ``root``; ``q_middle`` then turns the lower bone about the moved
    middle joint. New positions: ``middle' = root + q_root (middle - root)``, ``tip' = middle' + q_middle q_root
    (tip - middle)``. The middle joint ends in the plane of root, target and ``pole`` (its side of the line).
    """
    upper = np.linalg.norm(middle - root, axis=-1)
    lower = np.linalg.norm(tip - middle, axis=-1)
    to_target = target - root
    reach = np.clip(np.linalg.norm(to_target, axis=-1), np.abs(upper - lower) + 1e-9, upper + lower - 1e-9)
    aim = _unit(to_target)
    # the middle joint's angle from the aim line (law of cosines), on the pole's side of it
    cos_a = np.clip((upper ** 2 + reach ** 2 - lower ** 2) / (2 * np.maximum(upper * reach, EPSILON)), -1.0, 1.0)
    side = pole - root
    side = side - np.sum(side * aim, axis=-1, keepdims=True) * aim
    fallback = middle - root
    fallback = fallback - np.sum(fallback * aim, axis=-1, keepdims=True) * aim  # no usable pole: the current bend
    flat = np.linalg.norm(side, axis=-1, keepdims=True) < 1e-6
    side = _unit(np.where(flat, fallback, side))
    new_middle = root + upper[..., None] * (cos_a[..., None] * aim + np.sqrt(1 - cos_a ** 2)[..., None] * side)
    q_root = rotation_between(middle - root, new_middle - root)
    moved_tip = new_middle + rotate(q_root, tip - middle)
    new_tip = root + reach[..., None] * aim
    q_middle = rotation_between(moved_tip - new_middle, new_tip - new_middle)
    return q_root, q_middle


def chain_locals(above: np.ndarray, root: np.ndarray, middle: np.ndarray, tip: np.ndarray, q_root: np.ndarray,
                 q_middle: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The local rotations (quaternions, (..., 4) each) of a solved chain: world rotations (..., 3, 3) of the root's
    parent and of the three joints before solving, and the solver's turns. The tip keeps its world orientation."""
    r_root = quat_to_matrix(q_root) @ root
    r_middle = quat_to_matrix(quat_multiply(q_middle, q_root)) @ middle
    return tuple(matrix_to_quat(np.swapaxes(orthonormal(parent), -1, -2) @ orthonormal(rotation))
                 for parent, rotation in ((above, r_root), (r_root, r_middle), (r_middle, tip)))


def solve_two_bone(pose, chain: tuple[int, int, int], target: np.ndarray, pole: np.ndarray,
                   root_world: np.ndarray | None = None) -> None:
    """Write into ``pose`` (its world matrices up to date under ``root_world``) the local rotations of
    ``chain`` = (root, middle, tip) joints that put the tip at ``target``, bending towards ``pole`` (world cm).
    The tip keeps its world orientation (a foot stays flat)."""
    a, b, c = chain
    world = pose.world
    q_root, q_middle = two_bone_rotations(world[a, :3, 3], world[b, :3, 3], world[c, :3, 3], np.asarray(target, float),
                                          np.asarray(pole, float))
    parent = pose.parents[a]
    above = world[parent, :3, :3] if parent >= 0 else (np.eye(3) if root_world is None else root_world[:3, :3])
    locals_ = chain_locals(above, world[a, :3, :3], world[b, :3, :3], world[c, :3, :3], q_root, q_middle)
    for joint, q in zip(chain, locals_, strict=True):
        pose.rotations[joint] = q
    pose.dirty = True


def orthonormal(m: np.ndarray) -> np.ndarray:
    """The rotation part of (..., 3, 3) matrices that may carry a uniform scale."""
    return m / np.cbrt(np.maximum(np.abs(np.linalg.det(m)), EPSILON))[..., None, None]


def solve_ccd(pose, chain: list[int], target: np.ndarray, root_world: np.ndarray, iterations: int = 32,
              tolerance: float = 1e-3) -> float:
    """Cyclic coordinate descent for a longer chain (``chain``: joints from the first turned to the tip, each the
    parent of the next): each joint in turn, tip to root, turned so that the tip points at ``target``; bone lengths
    kept (only rotations change). Writes local rotations into ``pose`` (its world matrices kept up to date under
    ``root_world``); returns the distance left (cm)."""
    target = np.asarray(target, float)
    tip = chain[-1]
    pose.compute(root_world)
    for _ in range(iterations):
        for joint in reversed(chain[:-1]):
            world = pose.world
            here, end = world[joint, :3, 3], world[tip, :3, 3]
            turn = rotation_between(end - here, target - here)
            parent = pose.parents[joint]
            above = orthonormal(world[parent, :3, :3] if parent >= 0 else root_world[:3, :3])
            new_world = quat_to_matrix(turn) @ orthonormal(world[joint, :3, :3])
            pose.rotations[joint] = matrix_to_quat(above.T @ new_world)
            pose.compute(root_world)
        if np.linalg.norm(pose.world[tip, :3, 3] - target) < tolerance:
            break
    pose.dirty = True
    return float(np.linalg.norm(pose.world[tip, :3, 3] - target))
