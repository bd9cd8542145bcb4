"""MSP v1 on the wire: framing, the byte-stream parser, and the errors of a conversation with a
board (board/client.py holds the request/reply client, board/replies.py the reply matching)."""

from __future__ import annotations

from quadhil import protocol


class MspError(Exception):
    """Base class of every MSP failure; the message names the target and the command."""


class NoSuchPort(MspError):
    pass


class NoReply(MspError):
    pass


class LinkLost(MspError):
    """The port went away mid-conversation (unplugged, the emulator stopped, broken pipe)."""


class ErrorFrame(MspError):
    """The board answered `$M!`: unknown or refused command."""


class BadChecksum(MspError):
    pass


def encode(cmd: int, payload: bytes = b"", direction: bytes = b"<") -> bytes:
    if len(payload) > 255:
        raise ValueError(f"MSP v1 payload is at most 255 bytes, got {len(payload)}")
    crc = len(payload) ^ cmd
    for b in payload:
        crc ^= b
    return b"$M" + direction + bytes((len(payload), cmd)) + payload + bytes((crc,))


def request_frame(name: str, values: dict | None = None) -> bytes:
    """The complete `$M<` frame of a request, by message name, laid out per protocol.toml."""
    m = protocol.load()[name]
    return encode(m.id, m.inp.pack(values or {}) if m.inp else b"")


class FrameParser:
    """Incremental parser for `$M>` / `$M!` (and `$M<`) frames. feed() returns complete frames
    as (direction, cmd, payload); bad checksums are counted and reported as ("bad", cmd, b"")."""

    def __init__(self) -> None:
        self.buf = bytearray()
        self.bad_checksums = 0

    def feed(self, data: bytes) -> list[tuple[str, int, bytes]]:
        self.buf += data
        frames = []
        while True:
            start = self.buf.find(b"$M")
            if start < 0:
                del self.buf[:-1]
                return frames
            del self.buf[:start]
            if len(self.buf) < 5:
                return frames
            direction, size, cmd = chr(self.buf[2]), self.buf[3], self.buf[4]
            if direction not in "<>!":
                del self.buf[:2]
                continue
            if len(self.buf) < 6 + size:
                return frames
            payload = bytes(self.buf[5:5 + size])
            crc = size ^ cmd
            for b in payload:
                crc ^= b
            ok = crc == self.buf[5 + size]
            del self.buf[:6 + size]
            if ok:
                frames.append((direction, cmd, payload))
            else:
                self.bad_checksums += 1
                frames.append(("bad", cmd, b""))
