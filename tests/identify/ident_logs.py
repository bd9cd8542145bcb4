"""The synthetic flights of the identification tests and bench: the hidden parameters, the
waypoint flight that moves every axis, a motion-capture copy of a log, and the CLI as a user
runs it."""

import csv
import subprocess
import sys

import numpy as np

from quadhil import state
from quadhil.loop.runlog import MOTOR_COLUMNS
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


def mocap_copy(sim_log, path, seed=7):
    """States (with measurement noise) and motor pulses only, no sidecar: a motion-capture
    log of a free flight."""
    rng = np.random.default_rng(seed)
    rows = list(csv.DictReader(open(sim_log)))
    cols = ["t_s", *state.COLUMNS, *MOTOR_COLUMNS]
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for row in rows:
            x = np.array([float(row[c]) for c in state.COLUMNS])
            x += STATE_NOISE * rng.standard_normal(12)
            w.writerow([row["t_s"], *(f"{v:.6g}" for v in x), *(row[c] for c in MOTOR_COLUMNS)])
    return path


def quadhil(*argv) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "quadhil.cli", *map(str, argv)],
                          capture_output=True, text=True, timeout=300)
