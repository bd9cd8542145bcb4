"""Emulator speed: real-time factor of a firmware ELF alone in 8 ms lockstep steps, and the
per-step cost of the Python binding.

    python bench/bench_emulator.py [--elf FIRMWARE.elf] [--seconds 10] [--load PCT]

Default ELF: the flight firmware (.pio/build/megaatmega2560/firmware.elf) when it is built,
else the emulator's echo test firmware (built on the fly), whose CPU load --load sets.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FLIGHT_ELF = ROOT / ".pio" / "build" / "megaatmega2560" / "firmware.elf"


def test_firmware() -> Path:
    sys.path.insert(0, str(ROOT / "tests" / "emulator"))
    import fwbuild
    return fwbuild.build("echo")


def realtime_factor(elf: Path, seconds: float, step_ms: float, load: int | None) -> dict:
    from quadhil.emulator import Emulator
    with Emulator(elf) as emu:
        if load is not None:
            emu.uart_write(0, bytes([0xA6, load]))
        step = int(emu.frequency * step_ms / 1000)
        steps = int(seconds * 1000 / step_ms)
        run = emu.step_with_input
        t0 = time.perf_counter()
        for _ in range(steps):
            run(step, 0, b"")
        wall = time.perf_counter() - t0
        s = emu.stats()
    return {"rtf": s["emulated_s"] / wall, "mcps": s["cycles"] / wall / 1e6,
            "sleep": s["sleep_fraction"], "core_s": s["wall_s"], "wall_s": wall}


def binding_overhead(elf: Path, calls: int) -> dict:
    """Microseconds per call: an empty step through each entry point, and a bare ctypes call."""
    from quadhil.emulator import Emulator
    with Emulator(elf) as emu:
        emu.step(1000)
        lib, h = emu._lib, emu._h

        def per_call(fn) -> float:
            t0 = time.perf_counter()
            for _ in range(calls):
                fn()
            return (time.perf_counter() - t0) / calls * 1e6

        return {
            "bare ctypes call (qe_cycle)": per_call(lambda: lib.qe_cycle(h)),
            "empty step, C only (qe_step)": per_call(lambda: lib.qe_step(h, 0)),
            "empty Emulator.step": per_call(lambda: emu.step(0)),
            "empty Emulator.step_with_input + motors": per_call(
                lambda: emu.step_with_input(0, 0, b"")),
            "Emulator.motors_us": per_call(emu.motors_us),
            "Emulator.uart_read (nothing pending)": per_call(lambda: emu.uart_read(0)),
        }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--elf", type=Path, help="firmware ELF (default: flight firmware if built)")
    ap.add_argument("--seconds", type=float, default=10.0, help="emulated seconds per run")
    ap.add_argument("--step-ms", type=float, default=8.0, help="lockstep step")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--load", type=int, default=None,
                    help="echo test firmware only: percent of each 1 ms tick spent computing")
    ap.add_argument("--calls", type=int, default=200_000, help="calls per overhead figure")
    args = ap.parse_args()

    elf = args.elf or (FLIGHT_ELF if FLIGHT_ELF.exists() else test_firmware())
    print(f"firmware: {elf}")
    runs = [realtime_factor(elf, args.seconds, args.step_ms, args.load)
            for _ in range(args.repeats)]
    med = sorted(runs, key=lambda r: r["rtf"])[len(runs) // 2]
    every = ", ".join(f"{r['rtf']:.1f}" for r in runs)
    print(f"real-time factor: {med['rtf']:.1f}x  ({med['mcps']:.0f} Mcycles/s; median of "
          f"{args.repeats} runs of {args.seconds:g} emulated s in {args.step_ms:g} ms steps; "
          f"all: {every})")
    print(f"sleep fraction:   {med['sleep']:.3f}  (cycles the core slept; the rest it executed)")
    print(f"time in the core: {med['core_s'] / med['wall_s']:.1%} of the run's wall time")
    print("binding overhead per call:")
    for name, us in binding_overhead(elf, args.calls).items():
        print(f"  {name:42s} {us:6.2f} us")
    return 0


if __name__ == "__main__":
    sys.exit(main())
