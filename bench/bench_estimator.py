#!/usr/bin/env python3
"""The onboard attitude estimator's cost on the ATmega2560, cycle-exact: firmware/lib/fc's
attitude_estimator built with the firmware's compiler and flags into a bare AVR program that
runs it on pseudo-random MPU-6050 counts near 1 g (the accelerometer correction always active,
the worst case), then sleeps; the emulator's busy cycles with N updates minus those with none,
over N. update() runs once per IMU sample, write() once per sample to hand the state over.

    .venv/bin/python bench/bench_estimator.py [-n 2000]
"""

from __future__ import annotations

import argparse
import subprocess
import tempfile
from pathlib import Path

from quadhil.emulator import Emulator

ROOT = Path(__file__).resolve().parents[1]
LIB = ROOT / "firmware" / "lib" / "fc"
F_CPU = 16e6
RATE_HZ = 250

PROGRAM = r"""
#include <avr/interrupt.h>
#include <avr/sleep.h>
#include "attitude_estimator.h"

volatile int16_t sink;

int main() {
  fc::AttitudeEstimator f;
  fc::State s = {};
  uint16_t seed = 1;
  for (uint16_t k = 0; k < N_UPDATES; ++k) {
    int16_t gyro[3], acc[3];
    for (uint8_t i = 0; i < 3; ++i) {
      seed = seed * 25173u + 13849u;
      gyro[i] = static_cast<int16_t>(seed >> 8) - 128;     // +-8 deg/s
      acc[i] = static_cast<int16_t>((seed & 0xff) - 128);  // +-0.03 g
    }
    acc[2] -= 4096;                                        // 1 g on body z
    f.update(gyro, acc);
    if (WRITE) {
      f.write(s);
      sink = s.roll ^ s.pitch ^ s.yaw ^ s.p;
    }
  }
  sei();
  set_sleep_mode(SLEEP_MODE_IDLE);
  for (;;) sleep_mode();
}
"""


def build(folder: Path, n: int, write: bool) -> Path:
    src = folder / "main.cpp"
    src.write_text(PROGRAM)
    elf = folder / f"est-{n}-{int(write)}.elf"
    subprocess.run(["avr-g++", "-mmcu=atmega2560", f"-DF_CPU={int(F_CPU)}UL", "-Os",
                    "-std=gnu++14", f"-DN_UPDATES={n}", f"-DWRITE={int(write)}", f"-I{LIB}",
                    str(src), str(LIB / "attitude_estimator.cpp"), str(LIB / "fastmath.cpp"),
                    "-o", str(elf)], check=True)
    return elf


def busy_cycles(elf: Path) -> int:
    emu = Emulator(elf, boot_ms=0.0)
    try:
        emu.step(int(60 * F_CPU))  # the updates are done well within a minute, then it sleeps
        s = emu.stats()
        return s["cycles"] - s["sleep_cycles"]
    finally:
        emu.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("-n", type=int, default=2000, help="updates to average over")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        base = busy_cycles(build(folder, 0, False))
        update = (busy_cycles(build(folder, a.n, False)) - base) / a.n
        both = (busy_cycles(build(folder, a.n, True)) - base) / a.n
    print(f"attitude estimator on the ATmega2560 (avr-g++ -Os), mean of {a.n} updates:")
    print(f"  update(): {update:.0f} cycles ({update / 16:.1f} us)")
    print(f"  write():  {both - update:.0f} cycles ({(both - update) / 16:.1f} us)")
    print(f"  per IMU sample at {RATE_HZ} Hz: {both:.0f} cycles = "
          f"{100 * both * RATE_HZ / F_CPU:.2f} % of the CPU")


if __name__ == "__main__":
    main()
