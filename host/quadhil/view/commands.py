"""Checks on viewer commands (page or console) before they reach the loop.

The loop applies a command between two steps; a bad argument that slipped through would fail
there, inside the run (a setpoint outside the wire range raises in the step loop). So every
command is checked here, with the same rules the loop uses, and a bad one never leaves the
viewer."""

from __future__ import annotations

import math

from quadhil.loop import live
from quadhil import protocol
from quadhil.board.gains import GAIN_KEYS
from quadhil.scenario import Setpoint
from quadhil.errors import InputError

SETPOINT_KEYS = ("mode", "x", "y", "z", "roll", "pitch", "yaw")


def _number(value, name: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, not {value!r}") from None
    if not math.isfinite(v):
        raise InputError(f"{name} must be finite, not {v}")
    return v


def check(kind: str, args: dict | None = None, network: bool = False) -> dict:
    """The arguments to submit for `kind`, or ValueError. `network`: the command comes from a
    browser; such commands may not name files (record_start writes its default path only)."""
    if kind not in live.COMMANDS:
        raise InputError(f"unknown command {kind!r}; known: {', '.join(live.COMMANDS)}")
    args = dict(args or {})
    allowed = {"setpoint": SETPOINT_KEYS, "set_gains": ("loop", *GAIN_KEYS, "save"),
               "record_start": () if network else ("path",)}.get(kind, ())
    unknown = sorted(set(args) - set(allowed))
    if unknown:
        raise InputError(f"{kind}: unexpected argument(s) {', '.join(unknown)}")
    if kind == "setpoint":
        if not isinstance(args.get("mode", ""), str):
            raise InputError(f"setpoint mode must be a name, not {args['mode']!r}")
        out = {k: (v if k == "mode" else _number(v, k)) for k, v in args.items()}
        Setpoint(**out).msp()       # the mode and wire-range checks the loop would apply
        return out
    if kind == "set_gains":
        missing = [k for k in ("loop", *GAIN_KEYS) if k not in args]
        if missing:
            raise InputError(f"set_gains: missing {', '.join(missing)} "
                             "(QH_SET_GAINS sets all five)")
        protocol.load().loop_index(args["loop"])
        return {"loop": args["loop"], **{k: _number(args[k], k) for k in GAIN_KEYS},
                "save": bool(args.get("save", False))}
    if kind == "record_start" and "path" in args:
        return {"path": str(args["path"])}
    return args
