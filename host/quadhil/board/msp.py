"""MSP v1 client: framing, a byte-stream parser, and request/reply over any transport (pyserial
URLs: device paths, socket://host:port, loop://; or the in-process emulator)."""

from __future__ import annotations

import time
from typing import Protocol as TypingProtocol

from quadhil import protocol


class MspError(Exception):
    """Base class of every MSP failure; the message names the target and the command."""


class NoSuchPort(MspError):
    pass


class NoReply(MspError):
    pass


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


class Transport(TypingProtocol):
    name: str

    def write(self, data: bytes) -> None: ...

    def read(self, timeout: float) -> bytes: ...

    def close(self) -> None: ...


class SerialTransport:
    """A pyserial URL: /dev/ttyUSB0, socket://127.0.0.1:5760, loop://."""

    def __init__(self, url: str, baud: int | None = None) -> None:
        import serial

        self.name = url
        baud = baud or protocol.load().raw["link"]["baud"]
        try:
            self.port = serial.serial_for_url(url, baudrate=baud, timeout=0.01)
        except (serial.SerialException, ValueError, OSError) as e:
            raise NoSuchPort(f"cannot open {url}: {e}") from None

    def write(self, data: bytes) -> None:
        self.port.write(data)

    def read(self, timeout: float) -> bytes:
        self.port.timeout = timeout
        first = self.port.read(1)
        return first + self.port.read(self.port.in_waiting) if first else b""

    def read_nowait(self) -> bytes:
        n = self.port.in_waiting
        return self.port.read(n) if n else b""

    def close(self) -> None:
        self.port.close()


class MspClient:
    """Requests by message name with values as dicts; layouts come from protocol.toml."""

    def __init__(self, transport: Transport, timeout: float = 0.5, retries: int = 2) -> None:
        self.t = transport
        self.timeout = timeout
        self.retries = retries
        self.parser = FrameParser()
        self.proto = protocol.load()

    @classmethod
    def open(cls, url: str, **kw) -> "MspClient":
        return cls(SerialTransport(url), **kw)

    def close(self) -> None:
        self.t.close()

    def __enter__(self) -> "MspClient":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def send(self, name: str, values: dict | None = None) -> None:
        """Send without waiting for a reply (HIL state, SET_RAW_RC)."""
        self.t.write(request_frame(name, values))

    def request(self, name: str, values: dict | None = None) -> dict | str | None:
        m = self.proto[name]
        if m.reply == "none":
            raise ValueError(f"{name} has no reply; use send()")
        frame = request_frame(name, values)
        last = None
        for _ in range(self.retries + 1):
            self.t.write(frame)
            try:
                return self._await(m)
            except (NoReply, BadChecksum) as e:
                last = e
        raise last

    def _await(self, m: protocol.Message):
        deadline = time.monotonic() + self.timeout
        while (left := deadline - time.monotonic()) > 0:
            for direction, cmd, payload in self.parser.feed(self.t.read(min(left, 0.05))):
                if cmd != m.id:
                    continue
                if direction == "bad":
                    raise BadChecksum(f"{self.t.name}: reply to {m.name} failed its checksum")
                if direction == "!":
                    raise ErrorFrame(f"{self.t.name}: board refused {m.name} (id {m.id})")
                if direction != ">":
                    continue
                if m.reply == "ack":
                    return None
                if m.text is not None:
                    return payload.decode("ascii", "replace")
                try:
                    return m.out.unpack(payload)
                except ValueError as e:
                    raise MspError(f"{self.t.name}: {m.name} reply: {e}") from None
        raise NoReply(f"{self.t.name}: no reply to {m.name} (id {m.id}) within {self.timeout} s")
