import numpy as np
import pyrr
import pytest

from engine.maths import (
    compose,
    decompose,
    euler_to_matrix,
    euler_to_quat,
    invert_affine,
    matrix_to_euler,
    quat_multiply,
    quat_to_matrix,
    slerp,
)
from engine.maths.rotation import ROTATION_ORDERS

X, Y, Z = np.eye(3)


@pytest.mark.parametrize("axis, angles, maps", [
    (0, [90, 0, 0], (Y, Z)),   # +90 about x takes y to z
    (1, [0, 90, 0], (Z, X)),   # +90 about y takes z to x
    (2, [0, 0, 90], (X, Y)),   # +90 about z takes x to y
])
def test_quarter_turn_about_each_axis(axis, angles, maps):
    for order in ROTATION_ORDERS:
        m = euler_to_matrix(angles, order)
        np.testing.assert_allclose(m @ maps[0], maps[1], atol=1e-12)
        np.testing.assert_allclose(quat_to_matrix(euler_to_quat(angles, order)), m, atol=1e-12)


def test_order_is_the_product_of_axis_rotations():
    a = [90, 90, 0]  # rx = 90, ry = 90
    zyx = euler_to_matrix(a, "ZYX")  # Rz Ry Rx: x first
    xyz = euler_to_matrix(a, "XYZ")  # Rx Ry Rz: y first
    # hand computed: Ry(90) Rx(90) takes y -> z -> x ; Rx(90) Ry(90) takes y -> y -> z
    np.testing.assert_allclose(zyx @ Y, X, atol=1e-12)
    np.testing.assert_allclose(xyz @ Y, Z, atol=1e-12)
    assert not np.allclose(zyx, xyz)


def test_radians_and_degrees_agree():
    np.testing.assert_allclose(euler_to_matrix(np.radians([10, 20, 30]), "YZX", degrees=False),
                               euler_to_matrix([10, 20, 30], "YZX"))


@pytest.mark.parametrize("order", ROTATION_ORDERS)
def test_matrix_to_euler_round_trip(order):
    rng = np.random.default_rng(3)
    angles = rng.uniform(-170, 170, (200, 3))
    middle = "XYZ".index(order[1])
    angles[:, middle] = rng.uniform(-85, 85, 200)
    np.testing.assert_allclose(matrix_to_euler(euler_to_matrix(angles, order), order), angles, atol=1e-8)
    locked = angles.copy()
    locked[:, middle] = 90.0  # gimbal lock: angles differ but the rotation must come back
    m = euler_to_matrix(locked, order)
    np.testing.assert_allclose(euler_to_matrix(matrix_to_euler(m, order), order), m, atol=1e-8)


def test_quaternion_product_matches_pyrr_and_matrices():
    a = euler_to_quat([30, 0, 0], "XYZ")
    b = euler_to_quat([0, 0, 50], "XYZ")
    np.testing.assert_allclose(quat_to_matrix(quat_multiply(a, b)), quat_to_matrix(a) @ quat_to_matrix(b), atol=1e-12)
    # pyrr builds the same axis quaternions (x, y, z, w)
    np.testing.assert_allclose(a, pyrr.quaternion.create_from_x_rotation(np.radians(30)), atol=1e-12)


def test_slerp_halfway_and_against_pyrr():
    a = euler_to_quat([0, 0, 0])
    b = euler_to_quat([0, 90, 0])
    np.testing.assert_allclose(slerp(a, b, 0.5), euler_to_quat([0, 45, 0]), atol=1e-12)
    c = euler_to_quat([10, 70, -40])
    for t in (0.0, 0.25, 0.8, 1.0):
        ours = slerp(b, c, t)
        theirs = pyrr.quaternion.slerp(b, c, t)
        assert abs(abs(np.dot(ours, theirs / np.linalg.norm(theirs))) - 1) < 1e-9
    # takes the short way round when the quaternions are on opposite hemispheres
    np.testing.assert_allclose(quat_to_matrix(slerp(a, -b, 0.5)), quat_to_matrix(euler_to_quat([0, 45, 0])),
                               atol=1e-12)


def test_compose_decompose_and_invert():
    q = euler_to_quat([20, -35, 60])
    m = compose([1, 2, 3], q, [2, 3, 4])
    np.testing.assert_allclose(m[:3, 3], [1, 2, 3])
    np.testing.assert_allclose(m[:3, :3] @ X, quat_to_matrix(q) @ X * 2)  # T R S: scale first
    t, q2, s = decompose(m)
    np.testing.assert_allclose(t, [1, 2, 3])
    np.testing.assert_allclose(s, [2, 3, 4])
    np.testing.assert_allclose(quat_to_matrix(q2), quat_to_matrix(q), atol=1e-12)
    np.testing.assert_allclose(invert_affine(m) @ m, np.eye(4), atol=1e-12)


def test_one_matrix_to_a_quaternion_is_what_the_batch_gives_it():
    """A single 3x3 matrix takes a scalar path (Python floats): bit for bit the batch's quaternion, half turns and
    the identity included."""
    from engine.maths import matrix_to_quat, quat_to_matrix
    rng = np.random.default_rng(11)
    matrices = np.concatenate([quat_to_matrix(rng.normal(size=(2000, 4))),
                               np.array([np.eye(3), np.diag([1.0, -1, -1]), np.diag([-1.0, 1, -1]),
                                         np.diag([-1.0, -1, 1])])])
    batch = matrix_to_quat(matrices)
    assert np.array_equal(np.array([matrix_to_quat(m) for m in matrices]), batch)
    assert (batch[:, 3] >= 0).all()
