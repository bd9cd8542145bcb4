"""A board's PID gains over MSP: the loops and their gain names (protocol.toml), the firmware's
defaults, reading every loop, and writing one loop with read-back verification."""

from __future__ import annotations

import math

from quadhil import protocol
from quadhil.board.msp import MspError

GAIN_KEYS = protocol.load().gain_keys       # kp, ki, kd, i_limit, out_limit (QH_SET_GAINS order)
LOOPS = tuple(lp["name"] for lp in protocol.load().loops)


class GainMismatch(MspError):
    """The board reports different gains from those just written."""


def default_gains() -> dict[str, dict[str, float]]:
    """The firmware's factory gains of every loop (protocol.toml [[loop]])."""
    return {lp["name"]: {k: float(lp[k]) for k in GAIN_KEYS} for lp in protocol.load().loops}


def read_gains(client) -> dict[str, dict[str, float]]:
    """Every loop's gains, one QH_GAINS request per loop."""
    proto = protocol.load()
    gains = {}
    for i, name in enumerate(LOOPS):
        g = client.request("QH_GAINS", {"loop": i})
        gains[name] = {k: g[k] for k in proto.gain_keys}
    return gains


def write_gains(client, loop: str, gains: dict[str, float]) -> None:
    """QH_SET_GAINS for one loop (all five gains), then a QH_GAINS read-back that must agree."""
    i = protocol.load().loop_index(loop)
    client.request("QH_SET_GAINS", {"loop": i, **gains})
    back = client.request("QH_GAINS", {"loop": i})
    for k, v in gains.items():
        if not math.isclose(back[k], v, rel_tol=1e-6, abs_tol=1e-9):
            raise GainMismatch(f"the board reports {loop}.{k} = {back[k]} after writing {v}")
