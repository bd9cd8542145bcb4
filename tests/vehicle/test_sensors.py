"""The host-side sensor models: the MPU-6050's frames and signs, specific force, seeded noise and
bias; the MS5611's standard-atmosphere pressure over the field, its sign and seeded noise."""

import math

import numpy as np
import pytest

from quadhil import _dynamics
from quadhil.vehicle.sensors import (FIELD_ELEVATION_M, G_N, R_MOUNT, STANDARD_G, BaroModel,
                                    ImuModel, isa_pressure_pa)

LEVEL = (1.0, 0.0, 0.0, 0.0)


def quat(yaw=0.0, pitch=0.0, roll=0.0):
    return _dynamics.ypr_to_quat(np.radians([yaw, pitch, roll]))


def test_level_at_rest_reads_plus_1g_on_the_chip_s_up_axis():
    gyro, acc = ImuModel().measure((0, 0, 0), (0, 0, 0), LEVEL)
    np.testing.assert_allclose(acc, [0, 0, STANDARD_G], atol=1e-12)
    np.testing.assert_allclose(gyro, 0)


def test_free_fall_reads_zero():
    _, acc = ImuModel().measure((0, 0, 0), G_N, quat(10, 20, 30))
    np.testing.assert_allclose(acc, 0, atol=1e-12)


def test_the_mount_is_x_forward_z_up():
    np.testing.assert_array_equal(R_MOUNT, np.diag([1, -1, -1]))
    gyro, _ = ImuModel().measure((0.1, 0.2, 0.3), (0, 0, 0), LEVEL)
    np.testing.assert_allclose(gyro, [0.1, -0.2, -0.3])     # p, q, r about x, y (right), z (down)


@pytest.mark.parametrize("pitch, roll", [(0, 10), (15, 0), (-20, 35)])
def test_gravity_at_a_tilt(pitch, roll):
    th, ph = math.radians(pitch), math.radians(roll)
    _, acc = ImuModel().measure((0, 0, 0), (0, 0, 0), quat(25, pitch, roll))
    want = STANDARD_G * np.array([math.sin(th), math.sin(ph) * math.cos(th),
                                  math.cos(ph) * math.cos(th)])
    np.testing.assert_allclose(acc, want, atol=1e-12)


def test_a_push_reads_along_the_push():
    """Accelerated north (forward at yaw 0) and east (right at yaw 90 deg: chip x)."""
    _, acc = ImuModel().measure((0, 0, 0), (2.0, 0, 0), LEVEL)
    np.testing.assert_allclose(acc, [2.0, 0, STANDARD_G], atol=1e-12)
    _, acc = ImuModel().measure((0, 0, 0), (0, 3.0, 0), quat(yaw=90))
    np.testing.assert_allclose(acc, [3.0, 0, STANDARD_G], atol=1e-12)


def test_from_state_at_rest_ignores_the_free_fall_acceleration():
    state = {"rates": np.array([0.5, 0, 0]), "acc": G_N.copy(), "quat": quat(roll=10)}
    imu = ImuModel()
    np.testing.assert_allclose(imu.from_state(state)[1], 0, atol=1e-12)
    gyro, acc = imu.from_state(state, at_rest=True)
    np.testing.assert_allclose(gyro, 0)
    assert np.linalg.norm(acc) == pytest.approx(STANDARD_G)


def test_bias_and_seeded_noise():
    a = ImuModel(noise_gyro=0.01, noise_acc=0.1, bias_gyro=(0.02, 0, 0), bias_acc=(0, 0, 0.3),
                 seed=5)
    b = ImuModel(noise_gyro=0.01, noise_acc=0.1, bias_gyro=(0.02, 0, 0), bias_acc=(0, 0, 0.3),
                 seed=5)
    sa = np.array([np.concatenate(a.measure((0, 0, 0), (0, 0, 0), LEVEL)) for _ in range(4000)])
    sb = np.array([np.concatenate(b.measure((0, 0, 0), (0, 0, 0), LEVEL)) for _ in range(4000)])
    np.testing.assert_array_equal(sa, sb)
    np.testing.assert_allclose(sa.mean(axis=0), [0.02, 0, 0, 0, 0, STANDARD_G + 0.3], atol=0.01)
    np.testing.assert_allclose(sa.std(axis=0), [0.01] * 3 + [0.1] * 3, rtol=0.05)
    c = ImuModel(noise_gyro=0.01, seed=6).measure((0, 0, 0), (0, 0, 0), LEVEL)[0]
    assert not np.array_equal(c, sa[0, :3])
    assert a.meta()["seed"] == 5


@pytest.mark.parametrize("kw", [{"noise_gyro": -1.0}, {"bias_acc": (0, 0)},
                                {"bias_gyro": (math.nan, 0, 0)}])
def test_bad_parameters(kw):
    with pytest.raises(ValueError):
        ImuModel(**kw)


@pytest.mark.parametrize("altitude_m, pa", [(0.0, 101325.0), (1000.0, 89874.6), (-300.0, 104981.2),
                                            (5000.0, 54019.9)])
def test_isa_pressure_matches_the_standard_atmosphere_table(altitude_m, pa):
    assert isa_pressure_pa(altitude_m) == pytest.approx(pa, abs=0.2)   # ICAO Doc 7488 values


def test_baro_reads_the_field_pressure_falling_as_the_vehicle_climbs():
    b = BaroModel(noise_pa=0.0)
    assert b.measure(0.0) == isa_pressure_pa(FIELD_ELEVATION_M)
    up = b.measure(-1.25)                  # z is down: 1.25 m above the field
    assert isa_pressure_pa(FIELD_ELEVATION_M) - up == pytest.approx(14.8, abs=0.1)   # ~12 Pa/m


def test_baro_noise_is_seeded_white_and_of_the_given_size():
    a, b = BaroModel(seed=4), BaroModel(seed=4)
    x = np.array([a.measure(0.0) for _ in range(4000)])
    assert np.array_equal(x, [b.measure(0.0) for _ in range(4000)])
    assert np.std(x) == pytest.approx(1.2, rel=0.05)
    assert not np.array_equal(x, [BaroModel(seed=5).measure(0.0) for _ in range(4000)])
    assert BaroModel(seed=4).meta() == {"noise_pa": 1.2, "field_elevation_m": FIELD_ELEVATION_M,
                                        "temp_c": 25.0, "seed": 4}


@pytest.mark.parametrize("kw, message", [({"noise_pa": -1.0}, "noise_pa must be >= 0"),
                                         ({"field_elevation_m": 12000.0}, "outside -400..9000 m")])
def test_baro_refuses_bad_parameters(kw, message):
    with pytest.raises(ValueError, match=message):
        BaroModel(**kw)
