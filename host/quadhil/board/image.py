"""The emulated board is its EEPROM image: what a run flies is what the image holds, exactly as
a real board after a power cycle, unless a gain file or the factory defaults are chosen instead.

A BoardImage says where the gains come from and carries the bytes the emulated EEPROM starts
with; a run works on a copy, so the image it started from is never modified."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path

from quadhil.pio import repo_root

DEFAULT_EEPROM = Path(".quadhil") / "emu-eeprom.bin"


def default_eeprom_path() -> Path:
    return repo_root() / DEFAULT_EEPROM


def sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


@dataclass(frozen=True)
class BoardImage:
    kind: str                       # "eeprom", "file" (a gain file) or "factory"
    eeprom: bytes | None = None     # the emulated EEPROM's starting bytes; None: blank (factory)
    gains: dict = field(default_factory=dict)   # loop -> gains written at boot (a gain file)
    path: str | None = None         # the image or gain file
    digest: str | None = None       # sha256 of that file

    def describe(self) -> dict:
        """Where the flown gains came from, for a run's sidecar."""
        out = {"kind": self.kind, "path": self.path, "sha256": self.digest}
        if self.kind == "eeprom" and self.eeprom is None:
            out["note"] = "no image yet: the firmware's factory defaults"
        return out


def factory() -> BoardImage:
    """A blank EEPROM: the firmware starts from its compiled-in defaults."""
    return BoardImage("factory")


def from_eeprom(path: str | Path | None = None) -> BoardImage:
    """The emulated board's EEPROM image (default .quadhil/emu-eeprom.bin); a missing image is a
    board that has never saved anything, i.e. factory defaults."""
    p = Path(path) if path else default_eeprom_path()
    if not p.exists():
        return BoardImage("eeprom", path=str(p))
    data = p.read_bytes()
    return BoardImage("eeprom", eeprom=data, path=str(p), digest=sha256(data))


def with_gain_file(base: BoardImage, path: str | Path, gains: dict) -> BoardImage:
    """The base image (its configuration) with every loop's gains taken from a gain file."""
    p = Path(path)
    return BoardImage("file", eeprom=base.eeprom, gains=gains, path=str(p),
                      digest=sha256(p.read_bytes()))
