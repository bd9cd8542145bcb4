#!/usr/bin/env python3
"""Real-time factor of the emulated closed loop (the paper's 10 s x step, lockstep, one
process) and where the wall time goes: emulator (firmware + UART), dynamics (plant step),
Python (frame encoding, logging, telemetry parsing). Median of --repeat runs. Also, from the
same runs, the firmware-alone ceiling (emulated time over the emulator's share of the wall
time: the loop's RTF with a host that cost nothing) and the closed loop's fraction of it, the
host's cost per step (dynamics + Python), and, from one more run sampled every step (exact,
machine-independent), the firmware's busy cycles per 8 ms HIL period.

The runs take the native fast path (docs/design.md); there "python" is the rest of the step:
the kernel's own frame encoding, reply parsing and row formatting plus Python's work per
segment. --general flies them on the general Python path instead (the figures before it).

--source mocap or onboard flies the board on its emulated MPU-6050 (the default IMU noise
0.005 rad/s, 0.05 m/s^2, seed 1, as bench_firmware.py), on the native path too (the kernel
feeds the MPU-6050 and MS5611 from the plant).

    .venv/bin/python bench/bench_closed_loop.py [--axis x] [--repeat 5] [--general]
                                                [--source hil|mocap|onboard]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from quadhil import protocol, scenario
from quadhil.loop.lockstep import LockstepRun
from quadhil.pio import firmware_elf_path
from quadhil.vehicle.sensors import ImuModel


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--axis", default="x")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--elf", default=str(firmware_elf_path()))
    ap.add_argument("--general", action="store_true", help="the general Python path per step")
    ap.add_argument("--source", choices=protocol.load().enum("source"), default="hil")
    a = ap.parse_args()
    sc = scenario.step(a.axis)
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(a.repeat):
            run = LockstepRun(a.elf, sc, Path(tmp) / f"run{i}.csv", native=not a.general,
                              **board_sensors(a.source))
            path = "general" if a.general else run.general_path_reason or "native"
            results.append(run.run())
        busy = busy_per_period(a.elf, sc, Path(tmp) / "busy.csv", a.source)
    med = sorted(results, key=lambda r: r.realtime_factor)[len(results) // 2]
    print(f"closed loop, {sc.name}, source {a.source}, {med.sim_s:.1f} emulated s, {med.steps} "
          f"steps of 8 ms (path: {path})")
    print(f"real-time factor: median {med.realtime_factor:.1f}x "
          f"(runs: {', '.join(f'{r.realtime_factor:.1f}' for r in results)})")
    print(f"wall per step:    {1e6 * med.wall_s / med.steps:.0f} us")
    for part, t in med.breakdown.items():
        print(f"  {part:9s} {100 * t / med.wall_s:5.1f} %   {1e6 * t / med.steps:6.1f} us/step")
    print(f"firmware sleep fraction: {med.emulator['sleep_fraction']:.3f} "
          f"(CPU duty {100 * (1 - med.emulator['sleep_fraction']):.1f} %)")
    u = med.emulator["uart"][0]
    print(f"uart0: {u['in']} B in, {u['out']} B out, {u['dropped']} dropped")
    ceiling = med.sim_s / med.breakdown["emulator"]
    host = med.breakdown["dynamics"] + med.breakdown["python"]
    print(f"firmware alone (emulator share of the same runs): {ceiling:.1f}x real time; the "
          f"closed loop runs at {med.realtime_factor / ceiling:.2f} of it")
    print(f"host per step (dynamics + Python): {1e6 * host / med.steps:.1f} us")
    print(f"firmware busy per 8 ms HIL period: mean {busy.mean():.0f} cycles "
          f"({busy.mean() / 16:.0f} us), worst {busy.max():.0f} ({busy.max() / 16:.0f} us)")


def board_sensors(source: str) -> dict:
    """The run's state source and, off HIL, the MPU-6050 it needs (fresh: its noise restarts)."""
    imu = None if source == "hil" else ImuModel(noise_gyro=0.005, noise_acc=0.05, seed=1)
    return {"source": source, "imu": imu}


def busy_per_period(elf: str, sc, log: Path, source: str) -> np.ndarray:
    """Busy cycles (emulated minus asleep) of every flight step but the first."""
    busy, prev = [], {}

    def sample(run) -> None:
        s = run.emu.stats()
        if prev:
            busy.append((s["cycles"] - prev["c"]) - (s["sleep_cycles"] - prev["s"]))
        prev.update(c=s["cycles"], s=s["sleep_cycles"])

    LockstepRun(elf, sc, log, on_step=sample, **board_sensors(source)).run()
    return np.array(busy[1:], dtype=float)


if __name__ == "__main__":
    main()
