"""The emulated board is its EEPROM image: what a run flies is what the image holds, exactly as
a real board after a power cycle, unless a gain file or the factory defaults are chosen instead.

A BoardImage says where the gains come from and carries the bytes the emulated EEPROM starts
with; a run works on a copy, so the image it started from is never modified. read_slots() reads
the image's two config slots as the firmware does at boot (protocol.toml [eeprom],
firmware/lib/fc/config.h), so a command says which image a run flies before it boots."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path

from quadhil import protocol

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


def crc16(data: bytes, crc: int | None = None) -> int:
    """CRC-16/CCITT-FALSE, the image slots' (fc::crc16)."""
    ee = protocol.load().raw["eeprom"]
    crc = ee["crc_init"] if crc is None else crc
    for b in data:
        crc ^= b << 8
        for _ in range(8):
            crc = (crc << 1 ^ ee["crc_poly"]) & 0xFFFF if crc & 0x8000 else crc << 1 & 0xFFFF
    return crc


@dataclass(frozen=True)
class Slot:
    state: str          # "valid", "empty", "other_layout" or "corrupt"
    seq: int | None = None
    version: int | None = None


@dataclass(frozen=True)
class Slots:
    """What the firmware finds in an image's slots: status is the QH_BOARD_INFO config_status
    it will report (the host checks the CRC; the firmware's range checks may still refuse a
    slot), pick the slot it loads (None: its defaults)."""
    slots: tuple[Slot, Slot]
    status: str
    pick: int | None

    def warning(self, path: str) -> str | None:
        """One line when the image is corrupt or of another layout, saying what flies instead."""
        if self.status == "loaded_slot_corrupt":
            bad = 1 - self.pick
            return (f"{path}: config slot {bad} is corrupt (fails its CRC); the board flies "
                    f"slot {self.pick}'s image (save {self.slots[self.pick].seq})")
        if self.status == "defaults_bad_checksum":
            return (f"{path}: the EEPROM config is corrupt (no slot passes its CRC); the board "
                    "flies the firmware's defaults")
        if self.status == "defaults_old_layout":
            versions = sorted({s.version for s in self.slots if s.version is not None})
            return (f"{path}: the EEPROM config has another layout (version "
                    f"{', '.join(map(str, versions))}, this firmware reads "
                    f"{protocol.load().raw['eeprom']['config_version']}); the board flies the "
                    "firmware's defaults")
        return None


_WORSE = ("valid", "empty", "other_layout", "corrupt")
_NONE_VALID = {"empty": "defaults_erased", "other_layout": "defaults_old_layout",
               "corrupt": "defaults_bad_checksum"}


def _slot(data: bytes) -> Slot:
    ee = protocol.load().raw["eeprom"]
    head = ee["slot_header_bytes"]
    version = data[0]
    if version == 0xFF:
        return Slot("empty")
    if version != ee["config_version"]:
        return Slot("other_layout", version=version)
    seq = int.from_bytes(data[1:3], "little")
    length = int.from_bytes(data[3:5], "little")
    body = data[head:head + length]
    if len(body) != length or crc16(data[1:5] + body) != int.from_bytes(data[5:7], "little"):
        return Slot("corrupt", seq, version)
    return Slot("valid", seq, version)


def read_slots(data: bytes) -> Slots:
    """The two slots of an EEPROM image, and which one the firmware loads."""
    stride = protocol.load().raw["eeprom"]["slot_bytes"]
    slots = (_slot(data[:stride]), _slot(data[stride:2 * stride]))
    ok = [s.state == "valid" for s in slots]
    if not any(ok):
        worse = max(slots, key=lambda s: _WORSE.index(s.state))
        return Slots(slots, _NONE_VALID[worse.state], None)
    if all(ok):  # sequence numbers wrap: the later one is at most half the range ahead
        pick = 1 if (slots[1].seq - slots[0].seq) & 0xFFFF in range(1, 0x8000) else 0
    else:
        pick = ok.index(True)
    status = "loaded_slot_corrupt" if slots[1 - pick].state == "corrupt" else "loaded"
    return Slots(slots, status, pick)


@dataclass(frozen=True)
class BoardImage:
    kind: str                       # "eeprom", "file" (a gain file) or "factory"
    eeprom: bytes | None = None     # the emulated EEPROM's starting bytes; None: blank (factory)
    gains: dict = field(default_factory=dict)   # loop -> gains written at boot (a gain file)
    path: str | None = None         # the image or gain file
    digest: str | None = None       # sha256 of that file
    slots: Slots | None = None      # the image's config slots (None: no image)

    @property
    def warning(self) -> str | None:
        """One line when the image the run starts from is corrupt: what it flies instead."""
        return self.slots.warning(self.path) if self.slots else None

    def describe(self) -> dict:
        """Where the flown gains came from, for a run's sidecar."""
        out = {"kind": self.kind, "path": self.path, "sha256": self.digest}
        if self.kind == "eeprom" and self.eeprom is None:
            out["note"] = "no image yet: the firmware's factory defaults"
        if self.slots:
            out["config_status"] = self.slots.status
            out["config_slot"] = self.slots.pick
            if self.warning:
                out["note"] = self.warning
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
    return BoardImage("eeprom", eeprom=data, path=str(p), digest=sha256(data),
                      slots=read_slots(data))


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
