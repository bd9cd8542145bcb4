"""Builds the emulator's test firmwares (fw/*.c) with avr-gcc into build/test-fw/, skipping
those already newer than their sources. Used by the test session and the benchmark."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SRC = Path(__file__).resolve().parent / "fw"
OUT = ROOT / "build" / "test-fw"

# name -> (source, MCU, extra flags)
FIRMWARES = {
    "echo": ("echo.c", "atmega2560", []),
    "faults": ("faults.c", "atmega2560", []),
    # the same firmware without the qh_tick_count symbol: heartbeat supervision must switch off
    "faults_nohb": ("faults.c", "atmega2560", ["-Dqh_tick_count=no_heartbeat"]),
    "eeprom": ("eeprom.c", "atmega2560", []),
    "wrongmcu": ("wrongmcu.c", "atmega328p", []),
    "mpu": ("mpu.c", "atmega2560", []),
    "ppm": ("ppm.c", "atmega2560", []),
}


def build(name: str) -> Path:
    src, mcu, flags = FIRMWARES[name]
    elf = OUT / f"{name}.elf"
    inputs = [SRC / src, *SRC.glob("*.h"), Path(__file__)]
    if elf.exists() and elf.stat().st_mtime >= max(p.stat().st_mtime for p in inputs):
        return elf
    if not shutil.which("avr-gcc"):
        raise RuntimeError("avr-gcc is not installed (Debian: gcc-avr avr-libc)")
    OUT.mkdir(parents=True, exist_ok=True)
    tmp = elf.with_suffix(f".{os.getpid()}.tmp")  # parallel test workers may build it at once
    subprocess.run(["avr-gcc", f"-mmcu={mcu}", "-Os", "-Wall", "-Wextra", "-Werror", *flags,
                    "-o", str(tmp), str(SRC / src)], check=True)
    tmp.replace(elf)
    return elf


def build_all() -> dict[str, Path]:
    return {name: build(name) for name in FIRMWARES}
