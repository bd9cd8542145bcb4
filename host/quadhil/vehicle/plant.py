"""The emulated vehicle for a scenario: the C++ plant (rotors, virtual load cell, 6-DOF body)
configured from the scenario's rig and disturbances, plus seeded wind gusts."""

from __future__ import annotations

import math

import numpy as np

from quadhil import _dynamics, protocol, state
from quadhil.scenario import DOF_LETTERS, Scenario
from quadhil.vehicle.params import PARAM_PATHS
from quadhil.errors import InputError



class SimPlant:
    """The simulated vehicle of a closed loop: after each exchange with the board it takes the
    step with the motor pulses the board produced. Disarmed (all four at the minimum command)
    it rests on the stand and its state holds."""

    def __init__(self, plant: _dynamics.Plant, wind: np.ndarray, gust_std: float,
                 gust_tau: float, rng: np.random.Generator) -> None:
        self.plant = plant
        self.wind = wind
        self.gust = np.zeros(3)
        self.gust_std = gust_std
        self.gust_tau = gust_tau
        self.rng = rng
        self.motor_min = protocol.load().board["motor_min_us"]
        self.resting = True
        plant.set_wind(wind)
        self.state = self.state_vector()

    def step(self, motors_us: np.ndarray, dt: float) -> None:
        if self.gust_std:
            # Ornstein-Uhlenbeck gust: stationary std gust_std, correlation time gust_tau.
            a = math.exp(-dt / self.gust_tau)
            self.gust = a * self.gust + self.gust_std * math.sqrt(1 - a * a) \
                * self.rng.standard_normal(3)
            self.plant.set_wind(self.wind + self.gust)
        self.plant.step(motors_us, dt)

    # --- the closed loop's vehicle interface ---
    def before_exchange(self, t: float, dt: float) -> None:
        pass

    def after_exchange(self, motors_us: np.ndarray, dt: float) -> None:
        self.resting = motors_us.max() <= self.motor_min
        if not self.resting:
            self.step(motors_us, dt)
            self.state = self.state_vector()

    @property
    def wrench(self) -> np.ndarray:
        return self.plant.wrench_measured

    def state_vector(self) -> np.ndarray:
        return state.from_dynamics(self.plant.state)


def set_body_params(p: _dynamics.PlantParams, overrides: dict[str, float]) -> None:
    """PARAM_PATHS values into p's body, validated."""
    body = p.body
    for name, value in overrides.items():
        if name not in PARAM_PATHS:
            raise InputError(f"unknown plant parameter {name!r}; known: {', '.join(PARAM_PATHS)}")
        attr, i = PARAM_PATHS[name]
        if i is None:
            setattr(body, attr, value)
        else:
            v = np.array(getattr(body, attr))
            v[i] = value
            setattr(body, attr, v)
    body.validate()
    p.body = body


def make_plant(sc: Scenario, dt: float, overrides: dict[str, float]) -> SimPlant:
    p = _dynamics.PlantParams()
    set_body_params(p, overrides)
    d = sc.disturbances
    sensor = p.sensor
    sensor.noise_std = np.full(6, d.loadcell_noise)
    sensor.bias = np.array(d.loadcell_bias, dtype=float)
    sensor.seed = sc.seed
    p.sensor = sensor
    plant = _dynamics.Plant(p)
    plant.body.free_dof = [c in sc.free_dof for c in DOF_LETTERS]
    return SimPlant(plant, np.array(d.wind, dtype=float), d.gust_std, d.gust_tau,
                    np.random.default_rng([sc.seed, 1]))


def plant_meta(sp: SimPlant) -> dict:
    p = sp.plant.params
    b = p.body
    floats = lambda v: [float(x) for x in v]  # noqa: E731
    return {"mass_kg": b.mass, "inertia_kgm2": floats(b.inertia), "r_cm_c_m": floats(b.r_cm_c),
            "drag_force_Nspm": floats(b.drag_force),
            "drag_moment_Nmsprad": floats(b.drag_moment), "gust_std_N": sp.gust_std,
            "substeps": p.substeps, "free_dof": list(sp.plant.body.free_dof),
            "sensor": {"rate_hz": p.sensor.rate_hz, "lowpass_hz": p.sensor.lowpass_hz,
                       "noise_std": floats(p.sensor.noise_std), "bias": floats(p.sensor.bias),
                       "seed": p.sensor.seed}}
