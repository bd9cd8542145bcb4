"""Rigid body against closed-form solutions (the expected values are derived here, by hand)."""

import numpy as np
import pytest

from quadhil import _dynamics as dyn

M, G = 1.20, 9.80665
IXX, IYY, IZZ = 0.0112, 0.0112, 0.0205
KX, KZ, CX, CZ = 1.25, 0.10, 0.165, 0.005


def hold(wrench, n):
    return np.tile(np.asarray(wrench, dtype=float), (n, 1))


def test_defaults_are_the_paper_parameters():
    p = dyn.BodyParams()
    assert p.mass == M
    np.testing.assert_array_equal(p.inertia, [IXX, IYY, IZZ])
    np.testing.assert_array_equal(p.r_cm_c, [0.0, 0.0, -0.06])
    np.testing.assert_array_equal(p.drag_force, [1.25, 1.25, 0.10])
    np.testing.assert_array_equal(p.drag_moment, [0.165, 0.165, 0.005])
    assert dyn.RigidBody().substeps == 1


def test_free_fall_approaches_terminal_velocity_exponentially():
    """m dv/dt = m g - kz v: v = vt (1 - exp(-t/T)), vt = m g / kz, T = m / kz."""
    body = dyn.RigidBody()
    body.reset(vel=[5.0, 0.0, 0.0])
    dt, n = 0.008, 2500
    out = body.simulate(np.zeros((n, 6)), dt)
    t = out["t"]
    vt, T = M * G / KZ, M / KZ
    np.testing.assert_allclose(t, dt * np.arange(1, n + 1), rtol=1e-12)
    np.testing.assert_allclose(out["vel"][:, 2], vt * (1 - np.exp(-t / T)), rtol=1e-9)
    np.testing.assert_allclose(out["pos"][:, 2], vt * (t - T * (1 - np.exp(-t / T))), rtol=1e-9)
    # lateral: m dvx/dt = -kx vx
    np.testing.assert_allclose(out["vel"][:, 0], 5.0 * np.exp(-KX * t / M), rtol=1e-9)
    np.testing.assert_allclose(out["acc"][:, 2], G * np.exp(-t / T), rtol=1e-9)
    np.testing.assert_array_equal(out["rates"], 0.0)


@pytest.mark.parametrize("ypr", [(0.0, 0.0, 0.0), (0.7, 0.0, 0.0)])
def test_hover_thrust_through_c_gives_no_motion(ypr):
    """F_C = -m g b_z: r_C/Bcm is along b_z too, so no moment about the mass centre."""
    body = dyn.RigidBody()
    body.reset(pos=[1.0, -2.0, -3.0], ypr=ypr)
    q0 = body.state["quat"]
    out = body.simulate(hold([0, 0, -M * G, 0, 0, 0], 1250), 0.008)
    np.testing.assert_allclose(out["pos"], np.tile([1.0, -2.0, -3.0], (1250, 1)), atol=1e-12)
    np.testing.assert_allclose(out["vel"], 0.0, atol=1e-13)
    np.testing.assert_array_equal(out["rates"], 0.0)
    np.testing.assert_allclose(out["quat"], np.tile(q0, (1250, 1)), atol=1e-15)


@pytest.mark.parametrize(
    "axis, moment, inertia, drag",
    [(2, 0.01, IZZ, CZ), (0, 0.033, IXX, CX), (1, -0.02, IYY, CX)],
)
def test_constant_moment_spins_up_to_moment_over_drag(axis, moment, inertia, drag):
    """I dw/dt = M - c w: w = (M / c)(1 - exp(-t/T)), T = I / c; angle = integral of w."""
    body = dyn.RigidBody()
    wrench = np.zeros(6)
    wrench[3 + axis] = moment
    dt = 0.008 if axis == 2 else 0.001
    n = 2500 if axis == 2 else 400
    out = body.simulate(hold(wrench, n), dt)
    t = out["t"]
    w_ss, T = moment / drag, inertia / drag
    np.testing.assert_allclose(out["rates"][:, axis], w_ss * (1 - np.exp(-t / T)), rtol=1e-8)
    others = [i for i in range(3) if i != axis]
    np.testing.assert_array_equal(out["rates"][:, others], 0.0)
    angle = {0: 2, 1: 1, 2: 0}[axis]  # ypr order is (yaw, pitch, roll)
    if axis != 1:  # pitch leaves [-90, 90] deg; yaw and roll unwrap
        theta = np.unwrap(out["ypr"][:, angle])
        np.testing.assert_allclose(theta, w_ss * (t - T * (1 - np.exp(-t / T))), rtol=1e-8, atol=1e-12)
    assert out["rates"][-1, axis] == pytest.approx(w_ss, rel=1e-2)  # settled to M / c


def test_torque_free_spin_conserves_energy_and_angular_momentum():
    inertia = np.array([0.0112, 0.0150, 0.0205])
    body = dyn.RigidBody(dyn.BodyParams(inertia=inertia, drag_force=[0, 0, 0], drag_moment=[0, 0, 0]))
    body.reset(ypr=[0.3, -0.2, 0.1], rates=[0.2, 6.0, 0.3])  # near the unstable intermediate axis
    dt, n = 2e-4, 50000  # 10 s
    out = body.simulate(np.zeros((n, 6)), dt)
    w = out["rates"]
    energy = 0.5 * np.sum(inertia * w**2, axis=1)
    h_n = np.einsum("nij,nj->ni", dyn.quat_to_dcm(out["quat"]), inertia * w)
    w0 = np.array([0.2, 6.0, 0.3])
    e0 = 0.5 * np.sum(inertia * w0**2)
    h0 = dyn.quat_to_dcm(dyn.ypr_to_quat([0.3, -0.2, 0.1])) @ (inertia * w0)
    assert np.max(np.abs(energy - e0)) / e0 < 1e-9
    assert np.max(np.linalg.norm(h_n - h0, axis=1)) / np.linalg.norm(h0) < 1e-9
    assert np.ptp(w[:, 1]) > 6.0  # it really tumbles (the spin about y reverses)
    np.testing.assert_allclose(np.linalg.norm(out["quat"], axis=1), 1.0, atol=1e-15)


@pytest.mark.parametrize("force, expected", [
    ((2.0, 0.0, 0.0), (0.0, 0.06 * 2.0 / IYY, 0.0)),    # push forward below Bcm: nose up
    ((0.0, 3.0, 0.0), (-0.06 * 3.0 / IXX, 0.0, 0.0)),   # push right below Bcm: roll left
    ((0.0, 0.0, -11.0), (0.0, 0.0, 0.0)),               # along the offset: no moment
])
def test_lateral_force_at_c_gives_offset_moment(force, expected):
    """C is 0.06 m below Bcm (r_C/Bcm = +0.06 b_z): M_Bcm = r_C/Bcm x F_C."""
    body = dyn.RigidBody()
    acc, ang_acc = body.acceleration([*force, 0, 0, 0])
    np.testing.assert_allclose(ang_acc, expected, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(acc, np.array(force) / M + [0, 0, G], rtol=1e-14)


def test_general_offset_and_moment():
    r = np.array([0.01, -0.02, -0.05])
    body = dyn.RigidBody(dyn.BodyParams(r_cm_c=r))
    f, mc = np.array([1.0, -2.0, -9.0]), np.array([0.05, 0.02, -0.01])
    _, ang_acc = body.acceleration([*f, *mc])
    # moment about Bcm = M_C + r_C/Bcm x F, r_C/Bcm = -r, written out component-wise
    rc = -r
    m_cm = mc + [rc[1] * f[2] - rc[2] * f[1], rc[2] * f[0] - rc[0] * f[2], rc[0] * f[1] - rc[1] * f[0]]
    np.testing.assert_allclose(ang_acc, m_cm / [IXX, IYY, IZZ], rtol=1e-14)


def test_body_force_is_rotated_into_n():
    """Thrust on a vehicle pitched nose-up by 30 deg points up and back in N."""
    body = dyn.RigidBody(dyn.BodyParams(r_cm_c=[0, 0, 0]))
    body.reset(ypr=[0.0, np.radians(30), 0.0])
    acc, _ = body.acceleration([0, 0, -10.0, 0, 0, 0])
    np.testing.assert_allclose(acc, [-10 * np.sin(np.radians(30)) / M, 0, G - 10 * np.cos(np.radians(30)) / M],
                               rtol=1e-14)


def test_wind_force_in_n():
    body = dyn.RigidBody()
    body.reset(ypr=[1.0, 0.0, 0.0])
    body.set_wind([0.6, -1.2, 0.0])
    np.testing.assert_array_equal(body.wind, [0.6, -1.2, 0.0])
    acc, ang_acc = body.acceleration([0, 0, -M * G, 0, 0, 0])
    np.testing.assert_allclose(acc, [0.5, -1.0, 0.0], atol=1e-14)
    np.testing.assert_array_equal(ang_acc, 0.0)


def test_substeps_converge():
    """RK4: error ~ h^4, so splitting the step 2x shrinks the error ~16x."""
    wrench = [0.3, -0.2, -11.0, 0.01, -0.004, 0.002]

    def final(substeps, dt=0.05, n=40):
        body = dyn.RigidBody(substeps=substeps)
        body.reset(rates=[1.0, -2.0, 3.0])
        body.simulate(hold(wrench, n), dt)
        s = body.state
        return np.concatenate([s["pos"], s["vel"], s["quat"], s["rates"]])

    ref = final(64)
    e1, e2 = np.abs(final(1) - ref).max(), np.abs(final(2) - ref).max()
    assert 10 < e1 / e2 < 22


def test_state_snapshot_and_step_record():
    body = dyn.RigidBody()
    w = [0.1, 0.2, -11.0, 0.001, 0.002, 0.003]
    body.step(w, 0.008)
    s = body.state
    assert set(s) == {"t", "pos", "vel", "quat", "ypr", "rates", "acc", "ang_acc"}
    assert s["t"] == 0.008 == body.time
    np.testing.assert_array_equal(body.wrench, w)
    acc, ang_acc = body.acceleration(w)
    np.testing.assert_array_equal(s["acc"], acc)
    np.testing.assert_array_equal(s["ang_acc"], ang_acc)
    s["pos"][0] = 99.0  # a snapshot: editing it does not touch the body
    assert body.state["pos"][0] != 99.0


def test_simulate_matches_step_loop():
    rng = np.random.default_rng(1)
    wrenches = rng.normal(0, 1, (50, 6)) + [0, 0, -11, 0, 0, 0]
    a, b = dyn.RigidBody(substeps=2), dyn.RigidBody(substeps=2)
    out = a.simulate(wrenches, 0.008)
    for w in wrenches:
        b.step(w, 0.008)
    for key in ("pos", "vel", "quat", "rates"):
        np.testing.assert_array_equal(out[key][-1], b.state[key])
        np.testing.assert_array_equal(a.state[key], b.state[key])


def test_inputs_accept_lists_tuples_and_other_dtypes():
    body = dyn.RigidBody()
    body.step([0, 0, -11, 0, 0, 0], 0.01)
    body.step((0, 0, -11, 0, 0, 0), 0.01)
    body.step(np.array([0, 0, -11, 0, 0, 0], dtype=np.int32), 0.01)
    body.step(np.zeros((2, 6))[:, 0].repeat(3), 0.01)  # a non-contiguous-derived array
    assert body.time == pytest.approx(0.04)
