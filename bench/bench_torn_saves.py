#!/usr/bin/env python3
"""Torn saves: a config save cut at random points, and every image afterwards is the old one or
the new one, never a mix. Two ways of cutting a save of new pitch gains over old ones:

- cut: the firmware under the in-process emulator runs the save; the run stops at a random
  instant of it and the emulator closes, writing its EEPROM as it is at that instant (what a
  power cut leaves in a real board's EEPROM, and what SIGTERM does to `quadhil emu` mid-save);
- kill: `quadhil pid set pitch kp=... --save` killed with SIGKILL or SIGTERM at a random delay.

Each image is then read by the host (quadhil.board.image.read_slots) and booted: the pitch kp the
firmware flies must be the old or the new one, and the config_status it reports the host's.

    .venv/bin/python bench/bench_torn_saves.py [--cuts 500] [--kills 100]

tests/board/test_torn_saves.py runs a short version of both in CI.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from quadhil import protocol
from quadhil.board.client import open_target
from quadhil.board.gains import read_gains, write_gains
from quadhil.board.image import read_slots
from quadhil.board.msp import request_frame
from quadhil.pio import firmware_elf_path

OLD_KP, NEW_KP = 111.0, 222.0


def booted(path: Path, elf: Path) -> tuple[float, str]:
    """The pitch kp the firmware flies from the image at path, and the config_status it reports."""
    names = {v: k for k, v in protocol.load().enum("config_status").items()}
    with open_target("emu", eeprom=path, elf=elf) as c:
        status = names[c.request("QH_BOARD_INFO")["config_status"]]
        return read_gains(c)["pitch"]["kp"], status


def old_image(path: Path, elf: Path) -> bytes:
    """An image whose pitch kp is OLD_KP, saved twice so both slots hold a valid image."""
    path.unlink(missing_ok=True)
    with open_target("emu", eeprom=path, elf=elf) as c:
        pitch = read_gains(c)["pitch"]
        for kp in (OLD_KP - 1, OLD_KP):
            write_gains(c, "pitch", {**pitch, "kp": kp})
            c.request("EEPROM_WRITE")
    return path.read_bytes()


def save_window(path: Path, elf: Path, base: bytes) -> tuple[int, int]:
    """The emulated cycles, counted from the EEPROM_WRITE request, of the save's first and last
    EEPROM write (to 0.1 ms) of NEW_KP over `base`."""
    path.write_bytes(base)
    with open_target("emu", eeprom=path, elf=elf) as c:
        pitch = read_gains(c)["pitch"]
        write_gains(c, "pitch", {**pitch, "kp": NEW_KP})
        emu = c.t.emu
        start, before, changed = emu.cycle, emu.eeprom(), []
        emu.uart_write(0, request_frame("EEPROM_WRITE"))
        for _ in range(10_000):          # 1 s: the save takes a few ms
            emu.step(c.t.slice // 10)
            if emu.eeprom() != before:
                changed.append(emu.cycle - start)
                before = emu.eeprom()
            if emu.uart_read(0):
                return changed[0], changed[-1]
    raise RuntimeError("the save did not reply within 1 s")


def check(path: Path, elf: Path, tally: dict) -> None:
    """Counts the image at path as old, new or torn (the firmware's kp neither, or host and
    firmware disagreeing on what it holds)."""
    slots = read_slots(path.read_bytes())
    kp, status = booted(path, elf)
    kind = {OLD_KP: "old", NEW_KP: "new"}.get(kp, "torn")
    if kind != "torn" and (status != slots.status or status != "loaded"):
        kind = "torn"
    tally[kind] += 1


def cut(path: Path, elf: Path, base: bytes, at: int) -> None:
    """One save of NEW_KP over base, stopped `at` cycles after its request."""
    path.write_bytes(base)
    with open_target("emu", eeprom=path, elf=elf) as c:
        pitch = read_gains(c)["pitch"]
        write_gains(c, "pitch", {**pitch, "kp": NEW_KP})
        c.t.emu.uart_write(0, request_frame("EEPROM_WRITE"))
        c.t.emu.step(at)


def kill(path: Path, base: bytes, rng: random.Random, window_s: float) -> None:
    """`quadhil pid set pitch kp=NEW_KP --save` killed at a random instant of its run."""
    path.write_bytes(base)
    cmd = [sys.executable, "-m", "quadhil.cli", "pid", "set", "pitch", f"kp={NEW_KP:g}", "--save",
           "--eeprom", str(path)]
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    time.sleep(rng.uniform(0.0, window_s))
    p.send_signal(rng.choice([signal.SIGKILL, signal.SIGTERM]))
    p.wait()


def command_seconds(path: Path, base: bytes) -> float:
    """How long the uninterrupted command takes: kills are spread over it."""
    path.write_bytes(base)
    t0 = time.monotonic()
    subprocess.run([sys.executable, "-m", "quadhil.cli", "pid", "set", "pitch", f"kp={NEW_KP:g}",
                    "--save", "--eeprom", str(path)],
                   check=True, capture_output=True)
    return time.monotonic() - t0


def run(cuts: int, kills: int, folder: Path, seed: int = 1) -> dict:
    elf = firmware_elf_path()
    rng = random.Random(seed)
    path = folder / "eeprom.bin"
    base = old_image(path, elf)
    first, last = save_window(path, elf, base)
    margin = (last - first) // 20
    out = {"save_window_cycles": [first, last], "cut_during_save": 0,
           "cuts": {"old": 0, "new": 0, "torn": 0}, "kills": {"old": 0, "new": 0, "torn": 0}}
    for i in range(cuts):   # mostly inside the save; one in ten before it, one in ten after
        lo, hi = {8: (first - margin, first), 9: (last, last + margin)}.get(i % 10, (first, last))
        at = rng.randint(lo, hi)
        out["cut_during_save"] += first <= at < last
        cut(path, elf, base, at)
        check(path, elf, out["cuts"])
    if kills:
        window = command_seconds(path, base)
        out["command_s"] = round(window, 3)
        for _ in range(kills):
            kill(path, base, rng, window)
            check(path, elf, out["kills"])
        out["temporaries_left"] = sorted(p.name for p in folder.iterdir() if ".tmp" in p.name)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cuts", type=int, default=500)
    ap.add_argument("--kills", type=int, default=100)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    t0 = time.monotonic()
    with tempfile.TemporaryDirectory() as d:
        out = run(args.cuts, args.kills, Path(d), args.seed)
    out["wall_s"] = round(time.monotonic() - t0, 1)
    print(json.dumps(out, indent=2))
    return 0 if out["cuts"]["torn"] == out["kills"]["torn"] == 0 else 1


if __name__ == "__main__":
    os.environ.setdefault("PYTHONUNBUFFERED", "1")
    sys.exit(main())
