#!/usr/bin/env python3
"""Real-time factor of the emulated closed loop (the paper's 10 s x step, lockstep, one
process) and where the wall time goes: emulator (firmware + UART), dynamics (plant step),
Python (frame encoding, logging, telemetry parsing). Median of --repeat runs.

    .venv/bin/python bench/bench_closed_loop.py [--axis x] [--repeat 3]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from quadhil import scenario
from quadhil.loop.lockstep import LockstepRun
from quadhil.pio import firmware_elf_path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--axis", default="x")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--elf", default=str(firmware_elf_path()))
    a = ap.parse_args()
    sc = scenario.step(a.axis)
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(a.repeat):
            results.append(LockstepRun(a.elf, sc, Path(tmp) / f"run{i}.csv").run())
    med = sorted(results, key=lambda r: r.realtime_factor)[len(results) // 2]
    print(f"closed loop, {sc.name}, {med.sim_s:.1f} emulated s, {med.steps} steps of 8 ms")
    print(f"real-time factor: median {med.realtime_factor:.1f}x "
          f"(runs: {', '.join(f'{r.realtime_factor:.1f}' for r in results)})")
    print(f"wall per step:    {1e6 * med.wall_s / med.steps:.0f} us")
    for part, t in med.breakdown.items():
        print(f"  {part:9s} {100 * t / med.wall_s:5.1f} %   {1e6 * t / med.steps:6.1f} us/step")
    print(f"firmware sleep fraction: {med.emulator['sleep_fraction']:.3f} "
          f"(CPU duty {100 * (1 - med.emulator['sleep_fraction']):.1f} %)")
    u = med.emulator["uart"][0]
    print(f"uart0: {u['in']} B in, {u['out']} B out, {u['dropped']} dropped")


if __name__ == "__main__":
    main()
