"""Writing a firmware image through the board's stk500v2 bootloader with avrdude, then finding
the board running it: the connection sequence every port open of an Arduino Mega needs.

Opening the Mega's USB-serial port resets the chip (DTR); its bootloader listens for about a
second, then starts the application. A byte that arrives in that window makes the bootloader
take the link and keep it until its own timeout (about 5 s after the last byte), so a host says
nothing until the window is over."""

from __future__ import annotations

import selectors
import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from quadhil import protocol
from quadhil.board.msp import MspError

MCU = "atmega2560"
PROGRAMMER = "wiring"           # avrdude's stk500v2 with the Arduino's DTR reset
SYNC_S = 5.0                    # the bootloader answers avrdude's sign-on at once, or never
SIGNED_ON = "AVR device initialized"


class FlashError(MspError):
    """avrdude could not write the image: no bootloader answered, or the write failed."""


@dataclass
class FlashResult:
    bytes: int
    seconds: float
    log: str


def hex_image(elf: Path, folder: Path) -> Path:
    """The flash part of the ELF as Intel hex (the EEPROM section stays out: -D writes flash)."""
    out = folder / "firmware.hex"
    try:
        subprocess.run(["avr-objcopy", "-O", "ihex", "-R", ".eeprom", str(elf), str(out)],
                       check=True, capture_output=True, text=True)
    except FileNotFoundError:
        raise FlashError("avr-objcopy not found: install binutils-avr") from None
    except subprocess.CalledProcessError as e:
        raise FlashError(f"avr-objcopy cannot convert {elf}: {e.stderr.strip()}") from None
    return out


def _run_avrdude(cmd: list[str], port: str, timeout: float) -> str:
    """avrdude's log; killed when no bootloader signs on within SYNC_S or it runs past
    timeout (avrdude alone retries a silent port for ~30 s)."""
    try:
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    except FileNotFoundError:
        raise FlashError("avrdude not found: install the Debian package avrdude") from None
    sel = selectors.DefaultSelector()
    sel.register(proc.stderr, selectors.EVENT_READ)
    start, log, signed_on = time.monotonic(), b"", False
    try:
        while True:
            elapsed = time.monotonic() - start
            if not signed_on and elapsed > SYNC_S:
                raise FlashError(f"no bootloader answered on {port} within {SYNC_S:g} s "
                                 f"(is it an ATmega2560 board, just reset?)")
            if elapsed > timeout:
                raise FlashError(f"flashing {port} took longer than {timeout:g} s")
            if sel.select(0.05):
                chunk = proc.stderr.read1(4096)
                if not chunk:
                    break
                log += chunk
                signed_on = signed_on or SIGNED_ON.encode() in log
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait()
        sel.close()
        proc.stderr.close()
    text = log.decode(errors="replace")
    if proc.returncode != 0:
        errors = [ln for ln in text.splitlines() if "error" in ln and "TIOCM" not in ln]
        raise FlashError(f"avrdude failed on {port}: {(errors or ['exit %d' % proc.returncode])[-1]}")
    return text


def flash(elf: Path, port: str, timeout: float = 120.0) -> FlashResult:
    """Write and verify the ELF's flash image through the bootloader on `port`."""
    with tempfile.TemporaryDirectory(prefix="quadhil-flash-") as tmp:
        hexfile = hex_image(elf, Path(tmp))
        cmd = ["avrdude", "-c", PROGRAMMER, "-p", MCU,
               "-b", str(protocol.load().raw["link"]["baud"]), "-P", port, "-D",
               "-U", f"flash:w:{hexfile}:i"]
        t0 = time.monotonic()
        log = _run_avrdude(cmd, port, timeout)
        seconds = time.monotonic() - t0
    written = [ln for ln in log.splitlines() if "bytes of flash verified" in ln]
    n = int(written[-1].split()[1]) if written else 0
    return FlashResult(n, seconds, log)
