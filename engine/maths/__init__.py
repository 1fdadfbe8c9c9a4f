"""Rotations (Euler, quaternion, matrix), interpolation and TRS transforms, vectorised with numpy."""

from engine.maths.rotation import (
    euler_to_matrix,
    euler_to_quat,
    matrix_to_euler,
    matrix_to_quat,
    quat_multiply,
    quat_to_matrix,
    slerp,
)
from engine.maths.trs import compose, decompose, invert_affine, polar, unpack_stretch

__all__ = [
    "euler_to_matrix", "euler_to_quat", "matrix_to_euler", "matrix_to_quat",
    "quat_multiply", "quat_to_matrix", "slerp", "compose", "decompose", "invert_affine", "polar", "unpack_stretch",
]
