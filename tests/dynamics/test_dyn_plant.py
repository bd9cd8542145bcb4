"""Virtual load cell: rotor model, plus geometry and spin directions, sensor model, plant loop."""

import numpy as np
import pytest

from quadhil import _dynamics as dyn

M, G, ARM, RATIO, OMEGA_MAX = 1.20, 9.80665, 0.225, 0.016, 1100.0
KT = 30.0 / OMEGA_MAX**2


def ideal_params():
    """No noise, no bias, no filter."""
    p = dyn.PlantParams()
    p.sensor = dyn.SensorParams(lowpass_hz=np.inf)
    return p


def settle(plant, us, seconds=2.0, dt=0.008):
    us = np.asarray(us, dtype=float)
    for _ in range(round(seconds / dt)):
        plant.step(us, dt)


def clamped(params=None):
    """Vehicle held fixed: the load cell sees the rotors only."""
    plant = dyn.Plant(params or ideal_params())
    plant.body.free_dof = (False,) * 6
    return plant


def test_full_command_settles_to_120_newton():
    plant = clamped()
    settle(plant, [2000] * 4)
    np.testing.assert_allclose(plant.rotor_speed, OMEGA_MAX, rtol=1e-12)
    np.testing.assert_allclose(plant.wrench_true, [0, 0, -120.0, 0, 0, 0], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(plant.wrench_measured, [0, 0, -120.0, 0, 0, 0], rtol=1e-12, atol=1e-12)
    assert dyn.RotorParams().max_thrust == pytest.approx(30.0)


@pytest.mark.parametrize("us", [1000.0, 900.0, 0.0, -5.0])
def test_no_thrust_at_or_below_1000_us(us):
    plant = clamped()
    settle(plant, [us] * 4, 0.2)
    np.testing.assert_array_equal(plant.wrench_true, 0.0)
    np.testing.assert_array_equal(plant.rotor_speed, 0.0)


def test_speed_is_linear_in_pulse_and_thrust_quadratic():
    plant = clamped()
    settle(plant, [1250, 1500, 1750, 2500], 2.0)
    np.testing.assert_allclose(plant.rotor_speed, OMEGA_MAX * np.array([0.25, 0.5, 0.75, 1.0]), rtol=1e-12)


def test_first_order_lag():
    """From rest at full command: w(t) = w_max (1 - exp(-t / tau)), tau = 0.05 s."""
    plant = clamped()
    for k in range(1, 11):
        plant.step(np.full(4, 2000.0), 0.01)
        np.testing.assert_allclose(plant.rotor_speed, OMEGA_MAX * (1 - np.exp(-0.01 * k / 0.05)), rtol=1e-12)


def test_ccw_motors_2_and_3_yaw_the_body_nose_right():
    plant = clamped()
    settle(plant, [1400, 1600, 1600, 1400])
    t = KT * (OMEGA_MAX * np.array([0.4, 0.6, 0.6, 0.4])) ** 2
    w = plant.wrench_true
    assert w[5] > 0
    assert w[5] == pytest.approx(RATIO * (t[1] + t[2] - t[0] - t[3]), rel=1e-12)
    np.testing.assert_allclose(w[3:5], 0.0, atol=1e-12)
    assert w[2] == pytest.approx(-t.sum(), rel=1e-12)


@pytest.mark.parametrize("motor, axis, sign", [
    (3, 4, +1),  # motor 4 front: nose up, +pitch
    (0, 4, -1),  # motor 1 rear: nose down
    (2, 3, +1),  # motor 3 left: right wing down, +roll
    (1, 3, -1),  # motor 2 right: -roll
])
def test_one_motor_stronger_gives_the_plus_geometry_moment(motor, axis, sign):
    us = np.full(4, 1500.0)
    us[motor] = 1600.0
    plant = clamped()
    settle(plant, us)
    dt = KT * OMEGA_MAX**2 * (0.6**2 - 0.5**2)
    assert plant.wrench_true[axis] == pytest.approx(sign * ARM * dt, rel=1e-12)


@pytest.mark.parametrize("u, axis", [((0, 100, 0), 1), ((0, 0, 100), 0), ((100, 0, 0), 2)])
def test_eq12_mixer_signs_rotate_the_vehicle_the_positive_way(u, axis):
    """Eq. 12 with positive UP, UR or UY: positive pitch, roll or yaw moment and rate.

    Thrust is quadratic in the command, so a differential command also changes the sum of
    squares seen by the other axes: the commanded axis dominates rather than being alone.
    """
    uy, up, ur = u
    uz, pwm_min = 320, 1000
    pwm = np.array([-uy - up + uz, uy - ur + uz, uy + ur + uz, -uy + up + uz], dtype=float) + pwm_min
    plant = clamped()
    settle(plant, pwm)
    assert plant.wrench_true[3 + axis] > 0
    plant = dyn.Plant(ideal_params())
    settle(plant, pwm, 0.2)
    rates = plant.state["rates"]
    assert rates[axis] > 0.01
    assert np.all(np.abs(np.delete(rates, axis)) < 0.1 * rates[axis])


def test_weak_motor_is_modelled_per_rotor():
    p = ideal_params()
    p.rotors[0].kt = KT / 2  # motor 1 (rear) makes half the thrust
    assert p.rotors[0].kt == KT / 2 and p.rotors[1].kt == KT
    plant = clamped(p)
    settle(plant, [2000] * 4)
    w = plant.wrench_true
    assert w[2] == pytest.approx(-105.0, rel=1e-12)
    assert w[4] == pytest.approx(ARM * 15.0, rel=1e-12)  # the weak rear lets the nose rise
    p.rotors = [dyn.RotorParams(tau=0.1) for _ in range(4)]
    assert dyn.Plant(p).params.rotors[3].tau == 0.1


def test_hover_in_the_plant_holds_still():
    plant = dyn.Plant(ideal_params())
    w_hover = np.sqrt(M * G / 4 / KT)
    us = 1000.0 + 1000.0 * w_hover / OMEGA_MAX
    plant.reset(pos=[0, 0, -2.0], rotor_speed=np.full(4, w_hover))
    settle(plant, [us] * 4, 5.0)
    s = plant.state
    np.testing.assert_allclose(s["pos"], [0, 0, -2.0], atol=1e-9)
    np.testing.assert_allclose(s["rates"], 0.0, atol=1e-12)
    assert plant.time == pytest.approx(5.0)


def test_vehicle_climbs_at_full_throttle():
    plant = dyn.Plant()
    settle(plant, [2000] * 4, 0.5)
    s = plant.state
    assert s["vel"][2] < -10.0  # up is -z
    assert s["acc"][2] < 0


def noisy(seed, lowpass=np.inf, noise=(0.5, 0.5, 0.5, 0.01, 0.01, 0.01), bias=(0.0,) * 6):
    p = ideal_params()
    p.sensor = dyn.SensorParams(rate_hz=1000.0, lowpass_hz=lowpass, noise_std=noise, bias=bias, seed=seed)
    plant = clamped(p)
    plant.reset(rotor_speed=np.full(4, 600.0))
    return plant


def record(plant, n, us=None, dt=0.001):
    us = np.full(4, 1000 + 1000 * 600 / OMEGA_MAX) if us is None else np.asarray(us, float)
    out = []
    for _ in range(n):
        plant.step(us, dt)
        out.append(plant.wrench_measured)
    return np.array(out)


def test_sensor_noise_bias_and_reproducibility():
    bias = (0.2, -0.1, 0.3, 0.01, 0.0, -0.02)
    a = record(noisy(11, bias=bias), 20000)
    b = record(noisy(11, bias=bias), 20000)
    c = record(noisy(12, bias=bias), 20000)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    truth = noisy(11).wrench_true
    np.testing.assert_allclose(a.std(axis=0), [0.5, 0.5, 0.5, 0.01, 0.01, 0.01], rtol=0.03)
    np.testing.assert_allclose(a.mean(axis=0), truth + bias, atol=4 * 0.5 / np.sqrt(20000))
    # noise is white: no correlation between successive samples
    r = np.corrcoef(a[1:, 0], a[:-1, 0])[0, 1]
    assert abs(r) < 0.03


def test_reset_reseeds_the_noise():
    plant = noisy(5)
    a = record(plant, 100)
    plant.reset(rotor_speed=np.full(4, 600.0))
    np.testing.assert_array_equal(record(plant, 100), a)


def test_lowpass_step_response():
    """First-order low-pass sampled at 1 kHz: y_k / step = 1 - exp(-2 pi fc k / fs)."""
    p = ideal_params()
    p.rotors = [dyn.RotorParams(tau=1e-6)] * 4  # rotors follow the command at once
    p.sensor = dyn.SensorParams(rate_hz=1000.0, lowpass_hz=10.0)
    plant = clamped(p)
    y = record(plant, 100, us=[2000] * 4)[:, 2]
    k = np.arange(1, 101)
    np.testing.assert_allclose(y, -120.0 * (1 - np.exp(-2 * np.pi * 10.0 * k / 1000.0)), rtol=1e-9)


def test_sample_instants_inside_long_steps():
    """At 50 Hz with 8 ms steps the reading changes only in steps that contain a sample."""
    p = ideal_params()
    p.rotors = [dyn.RotorParams(tau=1e-6)] * 4
    p.sensor = dyn.SensorParams(rate_hz=50.0, lowpass_hz=np.inf)
    plant = clamped(p)
    readings = []
    for k in range(6):
        plant.step(np.full(4, 1100.0 + 100 * k), 0.008)  # t = 8, 16, 24, 32, 40, 48 ms
        readings.append(plant.wrench_measured[2])
    thrust = [-4 * KT * (OMEGA_MAX * 0.1 * (k + 1)) ** 2 for k in range(6)]
    # samples at 20 ms (during step 3, pulse of step 3) and 40 ms (step 5)
    np.testing.assert_allclose(readings, [0, 0, thrust[2], thrust[2], thrust[4], thrust[4]], rtol=1e-9)


def test_body_is_driven_by_the_measured_wrench():
    bias = (0.0, 0.0, 0.0, 0.0, 0.05, 0.0)
    p = ideal_params()
    p.sensor = dyn.SensorParams(lowpass_hz=np.inf, bias=bias)
    plant = dyn.Plant(p)
    plant.step(np.full(4, 1000.0), 0.008)
    np.testing.assert_array_equal(plant.body.wrench, plant.wrench_measured)
    assert plant.state["rates"][1] > 0  # the biased pitch moment moved the body


def test_set_wind_and_body_access():
    plant = dyn.Plant()
    plant.set_wind([1.0, 0.0, 0.0])
    np.testing.assert_array_equal(plant.body.wind, [1.0, 0.0, 0.0])
    plant.body.free_dof = (False, False, True, True, True, True)
    assert plant.body.free_dof[0] is False
