"""Synthetic flight logs, made once per session: the firmware under the emulator flying a
vehicle whose parameters (HIDDEN) differ from the model's defaults, with load-cell noise."""

import csv

import numpy as np
import pytest

from quadhil import state
from quadhil.experiments.costs import step_scenario
from quadhil.loop.lockstep import LockstepRun
from quadhil.loop.runlog import MOTOR_COLUMNS
from quadhil.pio import firmware_elf_path
from quadhil.scenario import Disturbances, Scenario, Setpoint

HIDDEN = {"kx": 1.6, "ky": 1.0, "kz": 0.2, "cx": 0.2, "cy": 0.13, "cz": 0.008, "mass": 1.35,
          "ixx": 0.013, "iyy": 0.0095, "izz": 0.022}
LC_NOISE = 0.01         # N and N m per channel: process noise, the body flies the noisy wrench
# A mocap / IMU-grade measurement noise on the logged states (m, m/s, rad, rad/s).
STATE_NOISE = np.array([0.002] * 3 + [0.01] * 3 + [0.002] * 3 + [0.01] * 3)


def waypoint_scenario() -> Scenario:
    """x, then y, then a climb with a yaw, then back: every axis moves."""
    sp = Setpoint(mode="position")
    sched = ((0.0, sp), (1.0, Setpoint("position", x=0.75)),
             (2.5, Setpoint("position", x=0.75, y=0.5)),
             (4.0, Setpoint("position", x=0.75, y=0.5, z=-0.8, yaw=0.5)),
             (5.5, Setpoint("position")))
    return Scenario(name="waypoints", duration=7.0, schedule=sched,
                    disturbances=Disturbances(loadcell_noise=LC_NOISE), seed=3)


@pytest.fixture(scope="session")
def elf():
    path = firmware_elf_path()
    assert path.exists(), f"{path} missing: scripts/setup.sh builds it"
    return path


@pytest.fixture(scope="session")
def sim_log(elf, tmp_path_factory):
    path = tmp_path_factory.mktemp("ident") / "waypoints.csv"
    LockstepRun(elf, waypoint_scenario(), path, plant_params=HIDDEN).run()
    return path


@pytest.fixture(scope="session")
def z_log(elf, tmp_path_factory):
    """The paper's z step on its rig (x and y held): nothing turns."""
    path = tmp_path_factory.mktemp("ident") / "step-z.csv"
    LockstepRun(elf, step_scenario("z", None, 4.0, 0, tail=0.0), path,
                plant_params=HIDDEN).run()
    return path


@pytest.fixture(scope="session")
def mocap_log(sim_log):
    """States (with measurement noise) and motor pulses only, no sidecar: a motion-capture
    log of a free flight."""
    rng = np.random.default_rng(7)
    rows = list(csv.DictReader(open(sim_log)))
    path = sim_log.with_name("mocap.csv")
    cols = ["t_s", *state.COLUMNS, *MOTOR_COLUMNS]
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for row in rows:
            x = np.array([float(row[c]) for c in state.COLUMNS])
            x += STATE_NOISE * rng.standard_normal(12)
            w.writerow([row["t_s"], *(f"{v:.6g}" for v in x), *(row[c] for c in MOTOR_COLUMNS)])
    return path
