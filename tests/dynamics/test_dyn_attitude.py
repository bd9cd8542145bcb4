"""Attitude conventions: quaternion, aerospace yaw-pitch-roll (3-2-1), paper body 1-2-3 (Eq. 11)."""

import numpy as np
import pytest

from quadhil import _dynamics as dyn

RNG = np.random.default_rng(7)


def rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def eq11(q1, q2, q3):
    """B_R_N, the paper's Eq. 11."""
    c1, s1, c2, s2, c3, s3 = np.cos(q1), np.sin(q1), np.cos(q2), np.sin(q2), np.cos(q3), np.sin(q3)
    return np.array([
        [c2 * c3, s3 * c1 + s1 * s2 * c3, s1 * s3 - s2 * c1 * c3],
        [-s3 * c2, c1 * c3 - s1 * s2 * s3, s1 * c3 + s2 * s3 * c1],
        [s2, -s1 * c2, c1 * c2],
    ])


def random_angles(n):
    return RNG.uniform([-np.pi, -np.pi / 2 + 1e-3, -np.pi], [np.pi, np.pi / 2 - 1e-3, np.pi], (n, 3))


def same_rotation(qa, qb):
    return np.minimum(np.abs(qa - qb).max(axis=-1), np.abs(qa + qb).max(axis=-1))


def test_ypr_is_rz_ry_rx_from_b_to_n():
    for yaw, pitch, roll in random_angles(50):
        r = dyn.quat_to_dcm(dyn.ypr_to_quat([yaw, pitch, roll]))
        np.testing.assert_allclose(r, rz(yaw) @ ry(pitch) @ rx(roll), atol=1e-15)


def test_body123_is_the_transpose_of_eq11():
    for a in random_angles(50):
        np.testing.assert_allclose(dyn.quat_to_dcm(dyn.body123_to_quat(a)).T, eq11(*a), atol=1e-15)


def test_quat_ypr_round_trip():
    angles = random_angles(1000)
    back = dyn.quat_to_ypr(dyn.ypr_to_quat(angles))
    np.testing.assert_allclose(back, angles, atol=1e-12)
    q = RNG.normal(size=(1000, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    assert same_rotation(dyn.ypr_to_quat(dyn.quat_to_ypr(q)), q).max() < 1e-14


def test_quat_body123_round_trip():
    angles = random_angles(1000)
    np.testing.assert_allclose(dyn.quat_to_body123(dyn.body123_to_quat(angles)), angles, atol=1e-12)
    q = RNG.normal(size=(1000, 4))
    assert same_rotation(dyn.body123_to_quat(dyn.quat_to_body123(q)),
                         q / np.linalg.norm(q, axis=1, keepdims=True)).max() < 1e-14


def test_ypr_body123_conversion_agrees_with_the_matrices():
    for a in random_angles(100):
        b = dyn.ypr_to_body123(a)
        np.testing.assert_allclose(eq11(*b).T, rz(a[0]) @ ry(a[1]) @ rx(a[2]), atol=1e-14)
        np.testing.assert_allclose(dyn.body123_to_ypr(b), a, atol=1e-12)


@pytest.mark.parametrize("ypr, body123", [
    ((0.5, 0.0, 0.0), (0.0, 0.0, 0.5)),    # pure yaw is q_rz
    ((0.0, 0.26, 0.0), (0.0, 0.26, 0.0)),  # pure pitch is q_ry
    ((0.0, 0.0, -0.4), (-0.4, 0.0, 0.0)),  # pure roll is q_rx
])
def test_single_axis_angles_coincide(ypr, body123):
    np.testing.assert_allclose(dyn.ypr_to_body123(ypr), body123, atol=1e-15)


@pytest.mark.parametrize("middle", [np.pi / 2, -np.pi / 2, np.pi / 2 - 1e-8, -np.pi / 2 + 1e-6])
def test_gimbal_lock_round_trips(middle):
    """At +-90 deg only one combination of the outer angles is defined; the rotation survives."""
    q = dyn.ypr_to_quat([0.3, middle, 0.1])
    ypr = dyn.quat_to_ypr(q)
    assert ypr[1] == pytest.approx(middle, abs=1e-7)
    assert same_rotation(dyn.ypr_to_quat(ypr), q) < 1e-7
    q = dyn.body123_to_quat([0.3, middle, 0.1])
    b = dyn.quat_to_body123(q)
    assert b[1] == pytest.approx(middle, abs=1e-7)
    assert same_rotation(dyn.body123_to_quat(b), q) < 1e-7


def test_quaternion_integration_follows_eq5():
    """Body 1-2-3 angle rates of the propagated quaternion equal Eq. 5 evaluated at U1..U3."""
    iso = dyn.BodyParams(inertia=[0.01, 0.01, 0.01], drag_moment=[0, 0, 0], gravity=0.0)
    for _ in range(20):
        a0 = RNG.uniform([-2, -1.2, -2], [2, 1.2, 2])
        w = RNG.normal(0, 2, 3)
        body = dyn.RigidBody(iso)  # torque-free, isotropic: the body rates stay constant
        body.reset(quat=dyn.body123_to_quat(a0), rates=w)
        h = 1e-4
        out = body.simulate(np.zeros((2, 6)), h)
        angles = dyn.quat_to_body123(np.vstack([dyn.body123_to_quat(a0), out["quat"]]))
        rates_fd = (angles[2] - angles[0]) / (2 * h)
        _, qy, qz = angles[1]
        eq5 = [
            (np.cos(qz) * w[0] - np.sin(qz) * w[1]) / np.cos(qy),
            np.sin(qz) * w[0] + np.cos(qz) * w[1],
            w[2] + np.tan(qy) * (np.sin(qz) * w[1] - np.cos(qz) * w[0]),
        ]
        np.testing.assert_allclose(rates_fd, eq5, rtol=1e-6, atol=1e-6)


def test_shapes_and_errors():
    assert dyn.quat_to_ypr([1, 0, 0, 0]).shape == (3,)
    assert dyn.quat_to_ypr(np.tile([1.0, 0, 0, 0], (5, 1))).shape == (5, 3)
    assert dyn.quat_to_dcm(np.tile([1.0, 0, 0, 0], (5, 1))).shape == (5, 3, 3)
    assert dyn.ypr_to_quat(np.zeros((0, 3))).shape == (0, 4)
    np.testing.assert_allclose(dyn.quat_to_ypr([2.0, 0, 0, 0]), 0.0)  # normalized first
    with pytest.raises(ValueError):
        dyn.quat_to_ypr([0, 0, 0, 0])
    with pytest.raises(ValueError):
        dyn.quat_to_ypr([1, 0, 0])
    with pytest.raises(ValueError):
        dyn.ypr_to_quat(np.zeros((2, 2, 3)))
