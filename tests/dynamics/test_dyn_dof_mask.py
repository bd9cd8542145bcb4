"""Constrained degrees of freedom: test rigs (1-DOF pitch stand, X and Y held for Z runs)."""

import math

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


def test_pitch_stand_pivots_about_the_load_cell_point():
    """x, y and z held: the stand holds C, so Bcm swings on its circle about C, only pitch moves."""
    body = dyn.RigidBody()
    body.reset(pos=[0.1, 0.2, -1.0])
    body.free_dof = mask(PITCH)
    r = np.array(body.params.r_cm_c)
    c = np.array([0.1, 0.2, -1.0]) - r
    out = body.simulate(random_wrenches(500), 0.008)
    pitch = 2.0 * np.arctan2(out["quat"][:, 2], out["quat"][:, 0])  # past 90 deg too
    # Bcm = C + R_y(pitch) r_Bcm/C, r on b-hat z: x = C_x + r_z sin, z = C_z + r_z cos
    expect = np.column_stack([c[0] + r[2] * np.sin(pitch), np.full(500, c[1]),
                              c[2] + r[2] * np.cos(pitch)])
    np.testing.assert_allclose(out["pos"], expect, atol=1e-12)
    np.testing.assert_array_equal(out["quat"][:, [1, 3]], 0.0)  # a rotation about y only
    np.testing.assert_array_equal(out["rates"][:, [0, 2]], 0.0)
    np.testing.assert_array_equal(out["ang_acc"][:, [0, 2]], 0.0)
    np.testing.assert_allclose(np.linalg.norm(out["pos"] - c, axis=1), np.linalg.norm(r))
    assert np.ptp(out["ypr"][:, 1]) > 0.01


def test_pitch_stand_spins_up_about_c_with_the_parallel_axis_inertia():
    """No gravity, isotropic drag: I_C dq/dt = My - (cy + k |r|^2) q with I_C = Iyy + m |r|^2;
    the load cell's force passes through the pivot and adds no moment."""
    p = dyn.BodyParams()
    p.gravity = 0.0
    p.drag_force = [1.25, 1.25, 1.25]
    body = dyn.RigidBody(p)
    body.free_dof = mask(PITCH)
    my, m, r2 = 0.02, p.mass, 0.06 ** 2
    i_c, c = p.inertia[1] + m * r2, p.drag_moment[1] + 1.25 * r2
    out = body.simulate(np.tile([0.5, 0.3, -5.0, 0.01, my, 0.02], (300, 1)), 0.001)
    t = out["t"]
    np.testing.assert_allclose(out["rates"][:, 1], my / c * (1 - np.exp(-c * t / i_c)), rtol=1e-9)


def test_pitch_stand_is_an_inverted_pendulum_with_bcm_above_c():
    """Unpowered, tipped 1 degree: gravity's moment m g |r| sin(pitch) about C grows the tilt
    as sqrt(m g |r| / I_C) at first (drag off)."""
    p = dyn.BodyParams()
    p.drag_moment = [0.0, 0.0, 0.0]
    p.drag_force = [0.0, 0.0, 0.0]
    body = dyn.RigidBody(p, 4)
    body.free_dof = mask(PITCH)
    body.reset(ypr=[0.0, math.radians(1.0), 0.0])
    out = body.simulate(np.zeros((25, 6)), 0.008)
    lam = math.sqrt(p.mass * p.gravity * 0.06 / (p.inertia[1] + p.mass * 0.06 ** 2))
    np.testing.assert_allclose(out["ypr"][:, 1], math.radians(1.0) * np.cosh(lam * out["t"]),
                               rtol=2e-3)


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
