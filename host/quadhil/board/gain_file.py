"""Gain files: every loop's PID gains as JSON, at full precision (the board's f32 values, which
JSON carries exactly), with their units and the versions they were made for. The same format is
what `pid save` / `pid load`, `--gains`, `tune` and `sweep` read and write.

    {"format": "quadhil-gains", "version": 1, "quadhil": "0.1.0",
     "loops": {"roll": {"kp": 190.0, ...}, ...},
     "units": {"roll": {"kp": "us/rad", ...}, ...}, "source": {...}}
"""

from __future__ import annotations

import json
from pathlib import Path

from quadhil import __version__, protocol
from quadhil.board.gains import GAIN_KEYS, LOOPS
from quadhil import files
from quadhil.files import write_atomic

FORMAT, VERSION = "quadhil-gains", 1


class GainFileError(ValueError):
    """A gain file or gain value the firmware would not accept; the message names the item."""


def _loop(name: str) -> dict:
    return protocol.load().loops[protocol.load().loop_index(name)]


def units(loop: str) -> dict[str, str]:
    """Each gain's unit: the loop's error is in rad or m, its output in us or rad."""
    lp = _loop(loop)
    e, u = lp["error_unit"], lp["output_unit"]
    return {"kp": f"{u}/{e}", "ki": f"{u}/({e} s)", "kd": f"{u}/({e}/s)", "i_limit": u,
            "out_limit": u}


def limits(loop: str) -> dict[str, tuple[float, float]]:
    """The range the firmware accepts for each gain of a loop (QH_SET_GAINS is refused
    outside it)."""
    c = protocol.load().raw["gain_range"]
    out_max = c["limit_max_us"] if _loop(loop)["output_unit"] == "us" else c["limit_max_rad"]
    return {"kp": (0.0, c["gain_max"]), "ki": (0.0, c["gain_max"]), "kd": (0.0, c["gain_max"]),
            "i_limit": (0.0, out_max), "out_limit": (0.0, out_max)}


def check_gain(loop: str, key: str, value: float) -> float:
    """value as the board would store it; a GainFileError gives the accepted range."""
    if loop not in LOOPS:
        raise GainFileError(f"unknown loop {loop!r}; loops are {', '.join(LOOPS)}")
    if key not in GAIN_KEYS:
        raise GainFileError(f"{loop}: unknown gain {key!r}; gains are {', '.join(GAIN_KEYS)}")
    lo, hi = limits(loop)[key]
    if not files.finite(value) or not lo <= value <= hi:
        shown = repr(value) if len(repr(value)) <= 24 else f"{repr(value)[:20]}..."
        raise GainFileError(f"{loop}.{key} = {shown} is outside the firmware's range "
                            f"[{lo:g}, {hi:g}] {units(loop)[key]}")
    return float(value)


def check_loops(gains: dict) -> dict[str, dict[str, float]]:
    """Every loop named with all five gains, each in range."""
    if not isinstance(gains, dict):
        raise GainFileError("expected an object of loops")
    out = {}
    for loop, g in gains.items():
        if not isinstance(g, dict):
            raise GainFileError(f"{loop}: expected an object of gains")
        missing = [k for k in GAIN_KEYS if k not in g]
        if loop in LOOPS and missing:
            raise GainFileError(f"{loop}: missing gain(s) {', '.join(missing)}")
        out[loop] = {k: check_gain(loop, k, v) for k, v in g.items()}
    return out


def document(gains: dict[str, dict[str, float]], source: dict | None = None) -> dict:
    return {"format": FORMAT, "version": VERSION, "quadhil": __version__,
            "loops": {n: {k: float(g[k]) for k in GAIN_KEYS} for n, g in gains.items()},
            "units": {n: units(n) for n in gains}, "source": source or {}}


def write(path: str | Path, gains: dict[str, dict[str, float]], source: dict | None = None) -> Path:
    """Write atomically (a failed write leaves any previous file whole)."""
    p = Path(path)
    check_loops(gains)
    p.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(p, (json.dumps(document(gains, source), indent=2) + "\n").encode())
    return p


def check_units(p: Path, given, loops) -> None:
    """The file's units, when it gives them, must be the firmware's for every loop it gives."""
    if given is None:
        return
    if not isinstance(given, dict):
        raise GainFileError(f"{p}: \"units\" must be an object of loops")
    for loop in loops if isinstance(loops, dict) else ():
        if loop in LOOPS and loop in given and given[loop] != units(loop):
            raise GainFileError(f"{p}: {loop}: units {given[loop]!r}; the firmware's are "
                                f"{units(loop)}")


def read(path: str | Path) -> dict[str, dict[str, float]]:
    """The loops of a gain file, validated; a GainFileError names the file and the item."""
    p = Path(path)
    try:
        doc = files.load_json(p, "a JSON gain file")
    except OSError as e:
        raise GainFileError(f"{p}: cannot read: {e.strerror or e}") from None
    except files.Refused as e:
        raise GainFileError(str(e)) from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise GainFileError(f"{p}: not a quadhil gain file (no \"format\": \"{FORMAT}\"; "
                            "write one with `quadhil pid save FILE`)")
    version = doc.get("version")
    if type(version) is not int or version != VERSION:
        raise GainFileError(f"{p}: gain file version {version!r}; this quadhil "
                            f"reads version {VERSION}")
    check_units(p, doc.get("units"), doc.get("loops"))
    try:
        return check_loops(doc.get("loops"))
    except GainFileError as e:
        raise GainFileError(f"{p}: {e}") from None
