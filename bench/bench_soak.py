#!/usr/bin/env python3
"""Soak: a long emulated flight in position mode along a repeating square of waypoints, with
gusts, load-cell noise and dropped HIL frames, checked for what must not drift: no firmware
resets, no receive errors (nothing corrupts a frame here, so every bad-frame counter stays 0),
no failsafe, the host's memory bounded, and the log whole (one parseable row per step, time
strictly increasing). Prints the figures.

    .venv/bin/python bench/bench_soak.py [--hours 1] [--drop 0.02] [--gust 0.5]

tests/closed_loop/test_soak.py runs a one-minute version of the same checks in CI.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import resource
import tempfile
import time
from pathlib import Path

from quadhil import scenario
from quadhil.loop.lockstep import LockstepRun
from quadhil.pio import firmware_elf_path

LEG_S = 20.0            # one side of the square
SIDE_M = 1.0
ALT_M = 1.0


def square(duration: float) -> tuple:
    """(t, setpoint) waypoints: the corners of a square at ALT_M, one per LEG_S, repeating."""
    corners = [(0.0, 0.0), (SIDE_M, 0.0), (SIDE_M, SIDE_M), (0.0, SIDE_M)]
    out, k = [], 0
    while k * LEG_S < duration:
        x, y = corners[k % 4]
        out.append((k * LEG_S, scenario.Setpoint(mode="position", x=x, y=y, z=-ALT_M,
                                                 yaw=math.radians(10.0 * (k % 4)))))
        k += 1
    return tuple(out)


def rss_kb() -> int:
    """The process's resident set now (kB), from /proc."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return 0


def soak(duration: float, folder: Path, drop: float = 0.02, gust: float = 0.5,
         lc_noise: float = 0.05, seed: int = 1) -> dict:
    sc = scenario.Scenario(
        name="soak", duration=duration, schedule=square(duration),
        disturbances=scenario.Disturbances(gust_std=gust, loadcell_noise=lc_noise, drop=drop),
        seed=seed)
    rss = []

    def sample(run) -> None:
        if run.loop.steps % 12500 == 1:        # every 100 s of flight
            rss.append(rss_kb())
    log = folder / "soak.csv"
    t0 = time.perf_counter()
    result = LockstepRun(firmware_elf_path(), sc, log, on_step=sample).run()
    wall = time.perf_counter() - t0
    rss.append(rss_kb())
    rows, last_t, monotonic = 0, -1.0, True
    with open(log, newline="") as f:
        r = csv.reader(f)
        header = next(r)
        for row in r:
            t = float(row[0])
            monotonic &= t > last_t and len(row) == len(header)
            last_t = t
            rows += 1
    tele = result.telemetry
    return {"emulated_s": result.sim_s, "wall_s": wall, "realtime_factor": result.sim_s / wall,
            "steps": result.steps, "rows": rows, "rows_whole_and_ordered": monotonic,
            "resets": result.emulator["resets"],
            "rx_bad": {k: tele[k] for k in ("rx_bad_crc", "rx_bad_size", "rx_bad_value",
                                            "rx_timeout")},
            "failsafe_count": tele["failsafe_count"],
            "hil_frames_mod_65536": tele["hil_frames"],     # a u16 counter on the board
            "rss_kb_first": rss[0], "rss_kb_last": rss[-1], "rss_kb_max": max(rss),
            "peak_rss_kb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss,
            "uart0_dropped": result.emulator["uart"][0]["dropped"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--hours", type=float, default=1.0)
    ap.add_argument("--drop", type=float, default=0.02)
    ap.add_argument("--gust", type=float, default=0.5)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        print(json.dumps(soak(a.hours * 3600.0, Path(tmp), a.drop, a.gust), indent=2))


if __name__ == "__main__":
    main()
