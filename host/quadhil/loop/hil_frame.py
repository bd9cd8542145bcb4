"""Encoding the QH_HIL_STATE frame from a state vector, on the 125 Hz hot path."""

from __future__ import annotations

import struct

import numpy as np

from quadhil.board import msp
from quadhil import protocol, state


class StateOutOfRange(ValueError):
    """The simulated state left what the wire can carry: the vehicle has diverged."""


class HilFrameEncoder:
    """state vector [x y z vx vy vz roll pitch yaw p q r] (SI) -> complete MSP frame bytes."""

    ORDER = state.NAMES

    def __init__(self) -> None:
        proto = protocol.load()
        msg = proto["QH_HIL_STATE"]
        fields = [f.name for f in msg.inp.fields]
        assert fields[0] == "seq" and sorted(fields[1:]) == sorted(self.ORDER), fields
        unit = {f.name: f.unit for f in msg.inp.fields}
        self.wire_index = [self.ORDER.index(n) for n in fields[1:]]
        self.inv_lsb = np.array([1.0 / proto.scale[unit[n]] for n in fields[1:]])
        self.names = fields[1:]
        self.fmt = struct.Struct(msg.inp.fmt)
        self.id = msg.id
        self.seq = 0

    def raw(self, state: np.ndarray) -> np.ndarray:
        raw = np.rint(state[self.wire_index] * self.inv_lsb)
        # The firmware rejects INT16_MIN (so every value can be negated): +-32767 is the range.
        bad = np.flatnonzero((np.abs(raw) > 32767) | ~np.isfinite(raw))
        if bad.size:
            i = bad[0]
            raise StateOutOfRange(f"state {self.names[i]} = {state[self.wire_index[i]]:.4g} is "
                                  f"beyond the HIL frame's range (+-{32767 / self.inv_lsb[i]:.4g})")
        return raw.astype(np.int64)

    def encode(self, state: np.ndarray) -> bytes:
        payload = self.fmt.pack(self.seq, *self.raw(state).tolist())
        self.seq = (self.seq + 1) & 0xFF
        return msp.encode(self.id, payload)
