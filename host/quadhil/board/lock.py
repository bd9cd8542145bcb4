"""The config lock as a host sees it (protocol.toml QH_LOCK): the user's key, and a record of
the boards this host locked, so that a lock cleared behind its back (an EEPROM write through
the bootloader, e.g. avrdude, which no firmware can refuse) is reported at the next connect.

The record (.quadhil/locks.json) names a board by its target: the device path, or the emulated
board's EEPROM image."""

from __future__ import annotations

import json
import os
from pathlib import Path

from quadhil import files, protocol
from quadhil.pio import repo_root
from quadhil.errors import InputError

KEY_ENV = "QUADHIL_LOCK_KEY"    # a key kept out of the process list
KEY_MAX = 0xFFFFFFFE            # 0 and 0xFFFFFFFF (an erased EEPROM) are no key
MODES = protocol.load().enum("lock")


def record_path() -> Path:
    return repo_root() / ".quadhil" / "locks.json"


def parse_key(text: str | None) -> int:
    """The user's key: a whole number 1 .. 2^32-2 (decimal or 0x hex); ValueError says why."""
    if text is None or not text.strip():
        raise InputError(f"give the lock's key: --key N, or N in ${KEY_ENV} (1 .. {KEY_MAX})")
    try:
        key = int(text.strip(), 0)
    except ValueError:
        raise InputError(f"the lock's key must be a whole number, got {text!r}") from None
    if not 1 <= key <= KEY_MAX:
        raise InputError(f"the lock's key must be 1 .. {KEY_MAX}, got {key}")
    return key


def key_from(given: str | None) -> int:
    return parse_key(given if given is not None else os.environ.get(KEY_ENV))


def status(client) -> dict:
    return client.request("QH_LOCK", {"lock": MODES["status"], "key": 0})


def _records() -> dict:
    try:
        doc = files.load_json(record_path(), "a lock record")
    except (OSError, files.Refused):
        return {}
    return doc if isinstance(doc, dict) else {}


def remember(target: str, locked: bool) -> None:
    """Note that this host locked (or unlocked) the board at `target`."""
    records = _records()
    if locked:
        records[target] = True
    else:
        records.pop(target, None)
    record_path().parent.mkdir(parents=True, exist_ok=True)
    files.write_atomic(record_path(), (json.dumps(records, indent=1) + "\n").encode())


def cleared_warning(target: str, locked_now: bool) -> str | None:
    """One line when this host locked the board at `target` and finds it unlocked: cleared
    outside quadhil. Said once: the record is then dropped."""
    if locked_now or not _records().get(target):
        return None
    remember(target, False)
    return (f"{target}: the config lock this host set is off: it was cleared outside quadhil "
            "(an EEPROM write through the bootloader, e.g. avrdude, or a chip erase); "
            "`quadhil lock on` sets it again")
