"""The wire protocol as data: loads protocol.toml (the single source of truth shared with the
firmware through the generated header) and packs/unpacks MSP payloads by message name."""

from __future__ import annotations

import struct
import tomllib
from dataclasses import dataclass
from functools import cache
from importlib import resources

from quadhil.errors import InputError

TYPE_CODES = {"u8": "B", "i8": "b", "u16": "H", "i16": "h", "u32": "I", "i32": "i", "f32": "f"}
C_TYPES = {"u8": "uint8_t", "i8": "int8_t", "u16": "uint16_t", "i16": "int16_t",
           "u32": "uint32_t", "i32": "int32_t", "f32": "float"}


@dataclass(frozen=True)
class Field:
    name: str
    type: str
    unit: str = ""      # a [scale] key (SI = raw * lsb) or a free-text unit
    count: int = 1

    @classmethod
    def parse(cls, spec: list) -> "Field":
        name, typ, *rest = spec
        if typ not in TYPE_CODES:
            raise InputError(f"protocol.toml: field {name!r} has unknown type {typ!r}")
        unit = rest[0] if rest else ""
        count = rest[1] if len(rest) > 1 else 1
        return cls(name, typ, unit, count)


@dataclass(frozen=True)
class Layout:
    fields: tuple[Field, ...]

    @property
    def fmt(self) -> str:
        return "<" + "".join(f"{f.count if f.count > 1 else ''}{TYPE_CODES[f.type]}"
                             for f in self.fields)

    @property
    def size(self) -> int:
        return struct.calcsize(self.fmt)

    def pack(self, values: dict) -> bytes:
        flat = []
        for f in self.fields:
            v = values[f.name]
            if f.count > 1:
                if len(v) != f.count:
                    raise InputError(f"field {f.name!r} needs {f.count} values, got {len(v)}")
                flat.extend(v)
            else:
                flat.append(v)
        try:
            return struct.pack(self.fmt, *flat)
        except struct.error as e:
            raise InputError(f"cannot pack {values}: {e}") from None

    def unpack(self, payload: bytes) -> dict:
        if len(payload) != self.size:
            raise InputError(f"payload is {len(payload)} bytes, layout needs {self.size}")
        flat = list(struct.unpack(self.fmt, payload))
        out = {}
        for f in self.fields:
            if f.count > 1:
                out[f.name], flat = flat[:f.count], flat[f.count:]
            else:
                out[f.name] = flat.pop(0)
        return out


@dataclass(frozen=True)
class Message:
    name: str
    id: int
    reply: str                  # "data", "ack" or "none"
    inp: Layout | None
    out: Layout | None
    text: str | None = None


@dataclass(frozen=True)
class Protocol:
    raw: dict
    messages: dict[str, Message]

    def __getitem__(self, name: str) -> Message:
        try:
            return self.messages[name]
        except KeyError:
            raise KeyError(f"no MSP message named {name!r} in protocol.toml") from None

    def by_id(self, msg_id: int) -> Message | None:
        return next((m for m in self.messages.values() if m.id == msg_id), None)

    @property
    def scale(self) -> dict[str, float]:
        return self.raw["scale"]

    @property
    def loops(self) -> list[dict]:
        return self.raw["loop"]

    def loop_index(self, name: str) -> int:
        names = [lp["name"] for lp in self.loops]
        if name not in names:
            raise InputError(f"unknown loop {name!r}; loops are {', '.join(names)}")
        return names.index(name)

    @property
    def step_period_s(self) -> float:
        """The HIL state period: one closed-loop step (1 / link.hil_rate_hz, 8 ms)."""
        return 1.0 / self.raw["link"]["hil_rate_hz"]

    @property
    def board(self) -> dict:
        return self.raw["board"]

    @property
    def boot_s(self) -> float:
        """Reset to ready to arm (board.boot_ms)."""
        return self.raw["board"]["boot_ms"] / 1000.0

    @property
    def msp_ready_s(self) -> float:
        """Reset to the first MSP answer (board.msp_ready_ms)."""
        return self.raw["board"]["msp_ready_ms"] / 1000.0

    def enum(self, name: str) -> dict[str, int]:
        return self.raw["enum"][name]

    @property
    def gain_keys(self) -> tuple[str, ...]:
        """A loop's full-precision gains, in QH_SET_GAINS order: kp, ki, kd, i_limit, out_limit."""
        return tuple(f.name for f in self["QH_SET_GAINS"].inp.fields if f.name != "loop")


def _layout(specs) -> Layout | None:
    return Layout(tuple(Field.parse(s) for s in specs)) if specs is not None else None


def parse(text: str) -> Protocol:
    raw = tomllib.loads(text)
    msgs = {}
    for m in raw["message"]:
        msg = Message(m["name"], m["id"], m["reply"], _layout(m.get("in")), _layout(m.get("out")),
                      m.get("text"))
        if msg.name in msgs or any(o.id == msg.id for o in msgs.values()):
            raise InputError(f"protocol.toml: duplicate message {msg.name} / id {msg.id}")
        if msg.inp is not None and msg.inp.size > raw["link"]["msp_payload_max"]:
            raise InputError(f"protocol.toml: {msg.name} request exceeds the MSP payload limit")
        msgs[msg.name] = msg
    return Protocol(raw, msgs)


@cache
def load() -> Protocol:
    return parse(resources.files("quadhil").joinpath("protocol.toml").read_text())
