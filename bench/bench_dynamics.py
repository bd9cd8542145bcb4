"""Benchmark of the dynamics core: C++ RK4, the Python binding per call, and plain numpy.

    python bench/bench_dynamics.py [--cxx build/dev/host/dynamics/bench_dynamics] [--steps N]

The closed loop needs < 400 us per 8 ms step including the emulator (>= 20x real time); the
plant's share is the Plant.step + Plant.state line.
"""

from __future__ import annotations

import argparse
import subprocess
import time
from pathlib import Path

import numpy as np

from quadhil import _dynamics as dyn

ROOT = Path(__file__).resolve().parent.parent
CXX_CANDIDATES = [ROOT / "build" / "dev" / "host" / "dynamics" / "bench_dynamics"]

WRENCH = np.array([0.4, -0.3, -11.77, 0.01, -0.02, 0.005])  # near hover, as the C++ bench
START = dict(quat=np.array([0.99, 0.05, 0.1, 0.02]) / np.linalg.norm([0.99, 0.05, 0.1, 0.02]),
             rates=np.array([0.3, -0.2, 0.5]))


def per_call(fn, n: int) -> float:
    """Seconds per call, best of 3."""
    best = np.inf
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        best = min(best, (time.perf_counter() - t0) / n)
    return best


class NumpyBody:
    """The equations of RigidBody (Eqs. 1-4 with quaternion kinematics), RK4, plain numpy."""

    def __init__(self, p: dyn.BodyParams):
        self.m, self.g = p.mass, p.gravity
        self.inertia, self.r_c_cm = np.array(p.inertia), -np.array(p.r_cm_c)
        self.kd, self.cd = np.array(p.drag_force), np.array(p.drag_moment)
        self.x = np.zeros(13)  # pos, vel, quat (w, x, y, z), rates
        self.x[6] = 1.0

    @staticmethod
    def rotate(q, v):
        u = q[1:]
        t = 2.0 * np.cross(u, v)
        return v + q[0] * t + np.cross(u, t)

    def f(self, x, force_b, moment_cm):
        vel, q, w = x[3:6], x[6:10], x[10:13]
        acc = (self.rotate(q, force_b) + [0.0, 0.0, self.m * self.g] - self.kd * vel) / self.m
        ang = (moment_cm - self.cd * w - np.cross(w, self.inertia * w)) / self.inertia
        qdot = 0.5 * np.array([
            -q[1] * w[0] - q[2] * w[1] - q[3] * w[2],
            q[0] * w[0] + q[2] * w[2] - q[3] * w[1],
            q[0] * w[1] - q[1] * w[2] + q[3] * w[0],
            q[0] * w[2] + q[1] * w[1] - q[2] * w[0],
        ])
        return np.concatenate([vel, acc, qdot, ang])

    def step(self, wrench, dt):
        force_b = wrench[:3]
        moment_cm = wrench[3:] + np.cross(self.r_c_cm, force_b)
        x = self.x
        k1 = self.f(x, force_b, moment_cm)
        k2 = self.f(x + 0.5 * dt * k1, force_b, moment_cm)
        k3 = self.f(x + 0.5 * dt * k2, force_b, moment_cm)
        k4 = self.f(x + dt * k3, force_b, moment_cm)
        x = x + dt / 6.0 * (k1 + 2.0 * (k2 + k3) + k4)
        x[6:10] /= np.linalg.norm(x[6:10])
        self.x = x


def run_cxx(path: Path | None, steps: int) -> None:
    exe = path or next((p for p in CXX_CANDIDATES if p.exists()), None)
    if exe is None or not exe.exists():
        print("C++ bench: executable not found (build the CMake target bench_dynamics, or pass --cxx)")
        return
    print(subprocess.run([str(exe), str(steps)], check=True, capture_output=True, text=True).stdout, end="")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cxx", type=Path, help="path of the C++ bench_dynamics executable")
    ap.add_argument("--steps", type=int, default=2_000_000, help="C++ RK4 steps")
    args = ap.parse_args()

    print("== C++ (one core) ==")
    run_cxx(args.cxx, args.steps)

    print("== Python binding, per call ==")
    body = dyn.RigidBody()
    body.reset(**START)
    t_step = per_call(lambda: body.step(WRENCH, 1e-3), 200_000)
    n_sim = 200_000
    wrenches = np.tile(WRENCH, (n_sim, 1))
    t0 = time.perf_counter()
    body.simulate(wrenches, 1e-3)
    t_sim = (time.perf_counter() - t0) / n_sim
    plant = dyn.Plant()
    us = np.full(4, 1320.0)
    t_plant = per_call(lambda: plant.step(us, 0.008), 100_000)
    t_state = per_call(lambda: plant.state, 100_000)
    t_wrench = per_call(lambda: plant.wrench_measured, 100_000)
    print(f"RigidBody.step:            {1e6 * t_step:7.2f} us/call  ({1 / t_step:,.0f} steps/s)")
    print(f"RigidBody.simulate:        {1e6 * t_sim:7.2f} us/step  ({1 / t_sim:,.0f} steps/s, with outputs)")
    print(f"Plant.step (8 ms):         {1e6 * t_plant:7.2f} us/call")
    print(f"Plant.state:               {1e6 * t_state:7.2f} us/call")
    print(f"Plant.wrench_measured:     {1e6 * t_wrench:7.2f} us/call")
    print(f"plant share of a 8 ms loop step (step + state): {1e6 * (t_plant + t_state):.1f} us of 400 us")

    print("== plain numpy, same equations ==")
    ref = dyn.RigidBody()
    ref.reset(**START)
    npb = NumpyBody(dyn.BodyParams())
    npb.x[6:10], npb.x[10:13] = START["quat"], START["rates"]
    t_np = per_call(lambda: npb.step(WRENCH, 1e-3), 5_000)
    npb.x[:] = 0.0
    npb.x[6:10], npb.x[10:13] = START["quat"], START["rates"]
    for _ in range(1000):
        npb.step(WRENCH, 1e-3)
        ref.step(WRENCH, 1e-3)
    s = ref.state
    diff = np.abs(npb.x - np.concatenate([s["pos"], s["vel"], s["quat"], s["rates"]])).max()
    print(f"numpy RK4 step:            {1e6 * t_np:7.2f} us/step  ({1 / t_np:,.0f} steps/s); "
          f"C++ binding is {t_np / t_step:.0f}x faster; states agree to {diff:.1e} after 1000 steps")


if __name__ == "__main__":
    main()
