#!/usr/bin/env python3
"""The barometer path's arithmetic on the ATmega2560, cycle-exact: firmware/lib/fc's MS5611
compensation (baro_compensation) and altitude filter (altitude_estimator) built with the
firmware's compiler and flags into a bare AVR program, run on pseudo-random raw conversions and
accelerometer counts near rest, then asleep; the emulator's busy cycles with N calls minus
those with none, over N. Per pressure sample the firmware runs pressure_x16() and baro(); per
temperature conversion (one in nine) temperature(); per IMU sample (250 Hz) imu().

    .venv/bin/python bench/bench_baro.py [-n 2000]

The driver's own cost, bus transfers included, is the firmware's poll_baro() row of
`quadhil profile --axis z --source onboard`.
"""

from __future__ import annotations

import argparse
import subprocess
import tempfile
from pathlib import Path

from bench_estimator import F_CPU, LIB, busy_cycles

IMU_HZ = 250
PRESSURE_HZ = 800 / 9       # 10 ms per conversion, 8 of every 9 pressure

PROGRAM = r"""
#include <avr/interrupt.h>
#include <avr/sleep.h>
#include "altitude_estimator.h"
#include "baro_compensation.h"

volatile int32_t sink;
const uint16_t prom[8] = {0x0070, 40127, 36924, 23317, 23282, 33464, 28312, 0x5a3b};

int main() {
  fc::BaroCompensation c;
  fc::AltitudeEstimator f;
  c.load(prom);
  c.temperature(8569150);
  for (uint8_t i = 0; i < 40; ++i) f.baro(c.pressure_x16(9085466), 10);  // ready: past the reference
  const int32_t down[3] = {0, 0, INT32_C(1) << 30};
  uint16_t seed = 1;
  for (uint16_t k = 0; k < N_CALLS; ++k) {
    seed = seed * 25173u + 13849u;
    const uint32_t raw = 8500000UL + (seed & 0x3fff);
    if (WHAT == 1) c.temperature(raw);
    if (WHAT == 2) sink = c.pressure_x16(raw + 585466UL);
    if (WHAT == 3) f.baro(1600144L + (seed & 0x1f), 10);
    if (WHAT == 4) {
      const int16_t acc[3] = {static_cast<int16_t>((seed & 0x3f) - 32), 0,
                              static_cast<int16_t>(-4096 + ((seed >> 8) & 0x3f) - 32)};
      f.imu(acc, down);
    }
  }
  sink = f.z();
  sei();
  set_sleep_mode(SLEEP_MODE_IDLE);
  for (;;) sleep_mode();
}
"""
WHAT = {1: "temperature()", 2: "pressure_x16()", 3: "baro()", 4: "imu()"}


def build(folder: Path, n: int, what: int) -> Path:
    src = folder / "main.cpp"
    src.write_text(PROGRAM)
    elf = folder / f"baro-{n}-{what}.elf"
    subprocess.run(["avr-g++", "-mmcu=atmega2560", f"-DF_CPU={int(F_CPU)}UL", "-Os",
                    "-std=gnu++14", f"-DN_CALLS={n}", f"-DWHAT={what}", f"-I{LIB}",
                    str(src), str(LIB / "baro_compensation.cpp"),
                    str(LIB / "altitude_estimator.cpp"), str(LIB / "fastmath.cpp"),
                    "-o", str(elf)], check=True)
    return elf


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("-n", type=int, default=2000, help="calls to average over")
    n = ap.parse_args().n
    cost = {}
    with tempfile.TemporaryDirectory() as tmp:
        for what in WHAT:
            base = busy_cycles(build(Path(tmp), 0, what))
            cost[what] = (busy_cycles(build(Path(tmp), n, what)) - base) / n
    print(f"barometer arithmetic on the ATmega2560 (avr-g++ -Os), mean of {n} calls:")
    for what, name in WHAT.items():
        print(f"  {name:15s} {cost[what]:6.0f} cycles ({cost[what] / 16:.1f} us)")
    per_s = (cost[1] * PRESSURE_HZ / 8 + (cost[2] + cost[3]) * PRESSURE_HZ + cost[4] * IMU_HZ)
    print(f"  per second ({PRESSURE_HZ:.1f} pressure samples, {PRESSURE_HZ / 8:.1f} temperatures, "
          f"{IMU_HZ} IMU samples): {per_s:.0f} cycles = {100 * per_s / F_CPU:.2f} % of the CPU")


if __name__ == "__main__":
    main()
