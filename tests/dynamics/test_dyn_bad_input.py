"""Bad input raises ValueError (TypeError for a wrong shape) and leaves the state untouched."""

import numpy as np
import pytest

from quadhil import _dynamics as dyn


def snapshot(obj):
    s = obj.state
    extra = [obj.wrench_measured, obj.rotor_speed] if isinstance(obj, dyn.Plant) else [obj.wrench]
    return np.concatenate([np.atleast_1d(s[k]) for k in sorted(s)] + extra)


@pytest.fixture
def body():
    b = dyn.RigidBody()
    b.reset(pos=[1, 2, 3], vel=[0.1, 0.2, 0.3], ypr=[0.1, 0.2, 0.3], rates=[0.4, 0.5, 0.6])
    b.step([0.1, 0, -11, 0, 0.01, 0], 0.008)
    return b


@pytest.fixture
def plant():
    p = dyn.Plant()
    for _ in range(10):
        p.step(np.full(4, 1400.0), 0.008)
    return p


BAD_WRENCHES = [
    [np.nan, 0, 0, 0, 0, 0],
    [0, 0, np.inf, 0, 0, 0],
    [0, 0, 0, 0, 0, -np.inf],
]


@pytest.mark.parametrize("wrench", BAD_WRENCHES)
def test_non_finite_wrench(body, wrench):
    before = snapshot(body)
    with pytest.raises(ValueError, match="finite"):
        body.step(wrench, 0.008)
    with pytest.raises(ValueError, match="finite"):
        body.acceleration(wrench)
    np.testing.assert_array_equal(snapshot(body), before)


@pytest.mark.parametrize("dt", [0.0, -0.008, np.nan, np.inf])
def test_bad_dt(body, plant, dt):
    before_b, before_p = snapshot(body), snapshot(plant)
    with pytest.raises(ValueError, match="dt"):
        body.step(np.zeros(6), dt)
    with pytest.raises(ValueError, match="dt"):
        plant.step(np.full(4, 1500.0), dt)
    with pytest.raises(ValueError, match="dt"):
        body.simulate(np.zeros((3, 6)), dt)
    np.testing.assert_array_equal(snapshot(body), before_b)
    np.testing.assert_array_equal(snapshot(plant), before_p)


def test_diverging_step_is_rejected(body):
    before = snapshot(body)
    with pytest.raises(ValueError, match="non-finite"):
        body.step([1e308, 0, 0, 0, 1e308, 0], 1e10)
    np.testing.assert_array_equal(snapshot(body), before)


def test_simulate_is_all_or_nothing(body):
    before = snapshot(body)
    wrenches = np.zeros((100, 6))
    wrenches[60, 2] = np.nan
    with pytest.raises(ValueError):
        body.simulate(wrenches, 0.008)
    np.testing.assert_array_equal(snapshot(body), before)
    with pytest.raises(ValueError, match=r"\(N, 6\)"):
        body.simulate(np.zeros(6), 0.008)
    with pytest.raises(ValueError):
        body.simulate(np.zeros((3, 5)), 0.008)


def test_bad_pulse_widths(plant):
    before = snapshot(plant)
    for us in ([np.nan, 1500, 1500, 1500], [1500, 1500, 1500, np.inf]):
        with pytest.raises(ValueError, match="pulse"):
            plant.step(us, 0.008)
    np.testing.assert_array_equal(snapshot(plant), before)


@pytest.mark.parametrize("kwargs", [
    dict(mass=-1.2), dict(mass=0.0), dict(mass=np.nan),
    dict(inertia=[-0.0112, 0.0112, 0.0205]), dict(inertia=[0.0112, 0.0, 0.0205]),
    dict(inertia=[0.001, 0.001, 0.0205]),  # violates the triangle inequality
    dict(r_cm_c=[0, 0, np.inf]), dict(drag_force=[-1, 1, 1]), dict(drag_moment=[0, 0, -0.1]),
    dict(gravity=np.nan),
])
def test_bad_body_params(kwargs):
    p = dyn.BodyParams(**kwargs)
    with pytest.raises(ValueError):
        p.validate()
    with pytest.raises(ValueError):
        dyn.RigidBody(p)
    pp = dyn.PlantParams()
    pp.body = p
    with pytest.raises(ValueError):
        dyn.Plant(pp)


def test_bad_substeps():
    with pytest.raises(ValueError, match="substeps"):
        dyn.RigidBody(substeps=0)
    p = dyn.PlantParams()
    p.substeps = -1
    with pytest.raises(ValueError, match="substeps"):
        dyn.Plant(p)


@pytest.mark.parametrize("kwargs", [
    dict(tau=0.0), dict(tau=-0.05), dict(pwm_min_us=2000.0, pwm_max_us=1000.0),
    dict(omega_max=0.0), dict(kt=-1e-5), dict(torque_ratio=np.nan),
])
def test_bad_rotor_params(kwargs):
    p = dyn.PlantParams()
    p.rotors[2] = dyn.RotorParams(**kwargs)
    with pytest.raises(ValueError, match="rotor"):
        dyn.Plant(p)


@pytest.mark.parametrize("kwargs", [
    dict(rate_hz=0.0), dict(rate_hz=np.inf), dict(lowpass_hz=0.0), dict(lowpass_hz=np.nan),
    dict(noise_std=[0, 0, -0.1, 0, 0, 0]), dict(bias=[np.nan, 0, 0, 0, 0, 0]),
])
def test_bad_sensor_params(kwargs):
    p = dyn.PlantParams()
    p.sensor = dyn.SensorParams(**kwargs)
    with pytest.raises(ValueError, match="sensor"):
        dyn.Plant(p)


def test_bad_arm_and_rotor_count():
    p = dyn.PlantParams()
    p.arm_length = 0.0
    with pytest.raises(ValueError, match="arm_length"):
        dyn.Plant(p)
    with pytest.raises(ValueError, match="4"):
        p.rotors = [dyn.RotorParams()] * 3


def test_bad_reset(body, plant):
    before = snapshot(body)
    with pytest.raises(ValueError, match="finite"):
        body.reset(pos=[0, np.nan, 0])
    with pytest.raises(ValueError, match="non-zero"):
        body.reset(quat=[0, 0, 0, 0])
    with pytest.raises(ValueError, match="not both"):
        body.reset(quat=[1, 0, 0, 0], ypr=[0, 0, 0])
    np.testing.assert_array_equal(snapshot(body), before)
    before = snapshot(plant)
    with pytest.raises(ValueError, match="rotor speed"):
        plant.reset(rotor_speed=[100, -1, 100, 100])
    with pytest.raises(ValueError, match="finite"):
        plant.reset(rates=[np.inf, 0, 0])
    np.testing.assert_array_equal(snapshot(plant), before)


def test_bad_wind(body):
    with pytest.raises(ValueError, match="wind"):
        body.set_wind([np.nan, 0, 0])
    np.testing.assert_array_equal(body.wind, 0.0)


@pytest.mark.parametrize("value", [[0, 0, 0, 0, 0], np.zeros((2, 6)), "abcdef", None])
def test_wrong_shape_or_type_is_a_type_error(body, value):
    with pytest.raises(TypeError):
        body.step(value, 0.008)
