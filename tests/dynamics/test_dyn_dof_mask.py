"""Constrained degrees of freedom: test rigs (1-DOF pitch stand, X and Y held for Z runs)."""

import numpy as np
import pytest

from quadhil import _dynamics as dyn

RNG = np.random.default_rng(3)
X, Y, Z, ROLL, PITCH, YAW = range(6)


def mask(*free):
    return tuple(i in free for i in range(6))


def random_wrenches(n):
    return RNG.normal(0, [3, 3, 3, 0.05, 0.05, 0.05], (n, 6)) + [0, 0, -11.0, 0, 0, 0]


def test_default_all_free_and_names():
    assert dyn.RigidBody().free_dof == (True,) * 6
    assert dyn.DOF_NAMES == ("x", "y", "z", "roll", "pitch", "yaw")


def test_pitch_stand_holds_everything_but_pitch():
    body = dyn.RigidBody()
    body.reset(pos=[0.1, 0.2, -1.0])
    body.free_dof = mask(PITCH)
    out = body.simulate(random_wrenches(500), 0.008)
    np.testing.assert_array_equal(out["pos"], np.tile([0.1, 0.2, -1.0], (500, 1)))
    np.testing.assert_array_equal(out["vel"], 0.0)
    np.testing.assert_array_equal(out["acc"], 0.0)
    np.testing.assert_array_equal(out["ypr"][:, [0, 2]], 0.0)  # yaw and roll
    np.testing.assert_array_equal(out["rates"][:, [0, 2]], 0.0)
    np.testing.assert_array_equal(out["ang_acc"][:, [0, 2]], 0.0)
    assert np.ptp(out["ypr"][:, 1]) > 0.01


def test_pitch_stand_spins_up_under_a_pitch_moment():
    """Pure pitch moment on the stand: Iyy dq/dt = My - cy q."""
    body = dyn.RigidBody()
    body.free_dof = mask(PITCH)
    my, iyy, cy = 0.02, 0.0112, 0.165
    # a lateral force adds the offset moment 0.06 Fx about y: F = 0.5 N
    out = body.simulate(np.tile([0.5, 0.3, -5.0, 0.01, my, 0.02], (300, 1)), 0.001)
    m_total = my + 0.06 * 0.5
    t = out["t"]
    np.testing.assert_allclose(out["rates"][:, 1], m_total / cy * (1 - np.exp(-cy * t / iyy)), rtol=1e-9)


def test_z_run_holds_x_and_y():
    body = dyn.RigidBody()
    body.reset(pos=[0.5, -0.25, 0.0])
    body.free_dof = mask(Z, ROLL, PITCH, YAW)
    body.set_wind([2.0, -1.0, 0.0])
    out = body.simulate(random_wrenches(400), 0.008)
    np.testing.assert_array_equal(out["pos"][:, :2], np.tile([0.5, -0.25], (400, 1)))
    np.testing.assert_array_equal(out["vel"][:, :2], 0.0)
    assert np.ptp(out["pos"][:, 2]) > 0.01
    assert np.ptp(out["ypr"][:, 0]) > 1e-3


def test_yaw_only_from_level():
    body = dyn.RigidBody()
    body.reset(ypr=[0.4, 0.0, 0.0])
    body.free_dof = mask(YAW)
    out = body.simulate(random_wrenches(300), 0.008)
    np.testing.assert_array_equal(out["ypr"][:, 1:], 0.0)
    assert np.ptp(out["ypr"][:, 0]) > 1e-3


def test_roll_only_keeps_yaw_and_pitch_at_any_attitude():
    body = dyn.RigidBody()
    body.reset(ypr=[0.4, 0.3, -0.1])
    body.free_dof = mask(ROLL)
    out = body.simulate(random_wrenches(300), 0.008)
    np.testing.assert_allclose(out["ypr"][:, 0], 0.4, atol=1e-14)
    np.testing.assert_allclose(out["ypr"][:, 1], 0.3, atol=1e-14)
    assert np.ptp(out["ypr"][:, 2]) > 1e-3


def test_constraining_zeroes_the_rates_and_reset_respects_the_mask():
    body = dyn.RigidBody()
    body.reset(vel=[1.0, 2.0, 3.0], rates=[0.1, 0.2, 0.3])
    body.free_dof = np.array(mask(Y, PITCH))
    s = body.state
    np.testing.assert_array_equal(s["vel"], [0.0, 2.0, 0.0])
    np.testing.assert_array_equal(s["rates"], [0.0, 0.2, 0.0])
    body.reset(vel=[1.0, 2.0, 3.0], rates=[0.1, 0.2, 0.3])
    np.testing.assert_array_equal(body.state["rates"], [0.0, 0.2, 0.0])
    assert body.free_dof == mask(Y, PITCH)
    body.free_dof = [1, 1, 1, 1, 1, 1]
    assert body.free_dof == (True,) * 6


def test_bad_mask():
    body = dyn.RigidBody()
    with pytest.raises(ValueError):
        body.free_dof = (True,) * 5
    with pytest.raises(TypeError):
        body.free_dof = 3
    assert body.free_dof == (True,) * 6
