"""Onboard sensors of the emulated vehicle: the MPU-6050's gyro and accelerometer readings from
the plant's state, in the chip's own axes, with seeded bias and white noise; the MS5611's
pressure from the plant's altitude in the standard atmosphere, with seeded white noise.

The chip is mounted x forward, z up (the firmware's imu.cpp assumes so), i.e. rotated 180 deg
about the body x axis: sensor = R_MOUNT @ body, with the body frame B x forward, y right, z down.
A gyro measures the body rates; an accelerometer measures specific force, the acceleration of
its case minus gravity, f_B = R_BN (a_N - g_N) with g_N = (0, 0, +g) in NED. At rest and level
it reads -g on body z, which is +1 g on the chip's z (up) axis.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from quadhil import _dynamics
from quadhil.errors import InputError

STANDARD_G = 9.80665
G_N = np.array([0.0, 0.0, STANDARD_G])
R_MOUNT = np.diag([1.0, -1.0, -1.0])    # sensor = R_MOUNT @ body

# The ISA troposphere (ICAO Doc 7488): sea-level pressure and temperature, lapse rate, and the
# exponent g M / (R L) of p = p0 (1 - L h / T0)^exponent.
ISA_P0_PA, ISA_T0_K, ISA_LAPSE_K_PER_M = 101325.0, 288.15, 0.0065
ISA_EXPONENT = STANDARD_G * 0.0289644 / (8.31432 * ISA_LAPSE_K_PER_M)   # its R* and M
FIELD_ELEVATION_M = 100.0       # the flying field above sea level (a lowland one)
MS5611_NOISE_PA = 1.2           # the datasheet's RMS resolution at OSR 4096 (0.012 mbar)


def isa_pressure_pa(altitude_m: float) -> float:
    """Static pressure of the standard atmosphere at a geopotential altitude (troposphere)."""
    return ISA_P0_PA * (1.0 - ISA_LAPSE_K_PER_M * altitude_m / ISA_T0_K) ** ISA_EXPONENT


def _vec3(v, name: str) -> np.ndarray:
    a = np.array(v, dtype=float).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise InputError(f"{name} needs 3 finite values, got {v!r}")
    return a


class ImuModel:
    """One MPU-6050 sample per call. Noise is white with the given standard deviation per axis
    and sample (rad/s, m/s^2); biases are constant offsets in the sensor axes (rad/s, m/s^2).
    The same seed repeats the same noise. The mounting error is zero: sensor = R_MOUNT @ body."""

    def __init__(self, noise_gyro: float = 0.0, noise_acc: float = 0.0,
                 bias_gyro: Sequence[float] = (0.0, 0.0, 0.0),
                 bias_acc: Sequence[float] = (0.0, 0.0, 0.0), seed: int = 0,
                 temp_c: float = 25.0) -> None:
        if not (noise_gyro >= 0 and noise_acc >= 0):
            raise InputError("noise standard deviations must be >= 0")
        self.noise_gyro, self.noise_acc = float(noise_gyro), float(noise_acc)
        self.bias_gyro = _vec3(bias_gyro, "bias_gyro")
        self.bias_acc = _vec3(bias_acc, "bias_acc")
        self.temp_c = float(temp_c)
        self.seed = seed
        self.rng = np.random.default_rng([seed, 2])

    def meta(self) -> dict:
        """The model's parameters, for a run log."""
        return {"noise_gyro": self.noise_gyro, "noise_acc": self.noise_acc,
                "bias_gyro": self.bias_gyro.tolist(), "bias_acc": self.bias_acc.tolist(),
                "seed": self.seed, "temp_c": self.temp_c}

    def measure(self, rates_b, acc_n, quat) -> tuple[np.ndarray, np.ndarray]:
        """(gyro, accel) in the sensor axes [rad/s, m/s^2] for body rates (p, q, r), the mass
        centre's N-frame acceleration and the attitude quaternion (w, x, y, z), B->N."""
        r_nb = _dynamics.quat_to_dcm(quat)      # v_N = R_NB v_B
        f_b = r_nb.T @ (np.asarray(acc_n, dtype=float) - G_N)
        gyro = R_MOUNT @ np.asarray(rates_b, dtype=float) + self.bias_gyro
        acc = R_MOUNT @ f_b + self.bias_acc
        if self.noise_gyro:
            gyro = gyro + self.noise_gyro * self.rng.standard_normal(3)
        if self.noise_acc:
            acc = acc + self.noise_acc * self.rng.standard_normal(3)
        return gyro, acc

    def from_state(self, state: dict, at_rest: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """measure() from a plant state dict (rates, acc, quat). at_rest: the vehicle sits still
        on its stand, whatever the free-flying state's acceleration says."""
        if at_rest:
            return self.measure((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), state["quat"])
        return self.measure(state["rates"], state["acc"], state["quat"])


class BaroModel:
    """One MS5611 pressure per call from the plant's N-frame z (down): the standard atmosphere
    at field_elevation_m - z, plus white noise of noise_pa standard deviation per sample. The
    same seed repeats the same noise; the chip's temperature is constant."""

    def __init__(self, noise_pa: float = MS5611_NOISE_PA,
                 field_elevation_m: float = FIELD_ELEVATION_M, temp_c: float = 25.0,
                 seed: int = 0) -> None:
        if not noise_pa >= 0:
            raise InputError("noise_pa must be >= 0")
        if not -400.0 <= field_elevation_m <= 9000.0:
            raise InputError(f"field_elevation_m {field_elevation_m!r} is outside -400..9000 m")
        self.noise_pa, self.field_elevation_m = float(noise_pa), float(field_elevation_m)
        self.temp_c = float(temp_c)
        self.seed = seed
        self.rng = np.random.default_rng([seed, 3])

    def meta(self) -> dict:
        """The model's parameters, for a run log."""
        return {"noise_pa": self.noise_pa, "field_elevation_m": self.field_elevation_m,
                "temp_c": self.temp_c, "seed": self.seed}

    def measure(self, z_m: float) -> float:
        """Pressure [Pa] at N-frame z [m] (down) above the field."""
        p = isa_pressure_pa(self.field_elevation_m - z_m)
        if self.noise_pa:
            p += self.noise_pa * self.rng.standard_normal()
        return p
