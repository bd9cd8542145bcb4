"""The emulated board is its EEPROM image: what a run flies is what the image holds, exactly as
a real board after a power cycle, unless a gain file or the factory defaults are chosen instead.

A BoardImage says where the gains come from and carries the bytes the emulated EEPROM starts
with; a run works on a copy, so the image it started from is never modified."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path


PROJECT_STATE = ".quadhil"
DEFAULT_EEPROM = Path(PROJECT_STATE) / "emu-eeprom.bin"
DEFAULT_EEPROM_HELP = (f"{DEFAULT_EEPROM} in the project: the nearest folder from here up that "
                       f"has {PROJECT_STATE}/, else here")


def project_dir() -> Path:
    """The project the commands work in, as .pio/ marks a PlatformIO project: the nearest folder
    from the current one up that holds .quadhil/, else the current folder (a first save creates
    .quadhil/ there). Never the quadhil clone unless the user works in it."""
    here = Path.cwd().resolve()
    return next((d for d in (here, *here.parents) if (d / PROJECT_STATE).is_dir()), here)


def default_eeprom_path() -> Path:
    """The project's emulated board: its EEPROM image."""
    return project_dir() / DEFAULT_EEPROM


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
    """The emulated board's EEPROM image (default the project's, default_eeprom_path()); a
    missing image is a board that has never saved anything, i.e. factory defaults."""
    p = Path(path) if path else default_eeprom_path()
    if not p.exists():
        return BoardImage("eeprom", path=str(p))
    data = p.read_bytes()
    return BoardImage("eeprom", eeprom=data, path=str(p), digest=sha256(data))


def default_board() -> BoardImage:
    """What a run flies when it is not told otherwise, from the CLI, the API and the pytest
    fixtures alike: the project's emulated board image, which is the factory defaults until
    something saved to it."""
    return from_eeprom(default_eeprom_path())


def with_gain_file(base: BoardImage, path: str | Path, gains: dict) -> BoardImage:
    """The base image (its configuration) with every loop's gains taken from a gain file."""
    p = Path(path)
    return BoardImage("file", eeprom=base.eeprom, gains=gains, path=str(p),
                      digest=sha256(p.read_bytes()))
