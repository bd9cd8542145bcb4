"""Requests to a board by message name, values as dicts laid out per protocol.toml, over any
transport; and opening a target by name (a port, a pyserial URL, or `emu`)."""

from __future__ import annotations

from pathlib import Path

from quadhil import protocol
from quadhil.board.msp import BadChecksum, ErrorFrame, MspError, NoReply, NoSuchPort, request_frame
from quadhil.board.replies import ReplyMatcher
from quadhil.board.transport import EmulatorTransport, Transport, open_transport
from quadhil.board.image import default_eeprom_path
from quadhil.pio import firmware_elf

_POLL_S = 0.05
# A partial frame a previous client left is dropped by the board once its bytes have stopped
# for link.msp_frame_timeout_ms: a new client stays silent that long before its first request.
RESYNC_S = (protocol.load().raw["link"]["msp_frame_timeout_ms"] + 1) / 1000.0


class MspClient:
    """settle_s: silence before the first request, e.g. a port open that resets the board
    waits out its bootloader and boot (settle_s())."""

    def __init__(self, transport: Transport, timeout: float = 0.5, retries: int = 2,
                 settle_s: float = 0.0) -> None:
        self.t = transport
        self.settle_s = settle_s
        self.timeout = timeout          # per attempt, in the transport's time (emulated or wall)
        self.retries = retries
        self.matcher = ReplyMatcher()
        self.proto = protocol.load()
        self.synced = False

    @classmethod
    def open(cls, url: str, **kw) -> "MspClient":
        return cls(open_transport(url), **kw)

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
        """Send and wait for the reply, retrying on silence or a garbled reply; a refusal
        (`$M!`) raises ErrorFrame at once."""
        m = self.proto[name]
        if m.reply == "none":
            raise ValueError(f"{name} has no reply; use send()")
        frame = request_frame(name, values)
        if not self.synced:
            deadline = self.t.now() + max(RESYNC_S, self.settle_s)
            while (left := deadline - self.t.now()) > 0:
                self.matcher.feed(self.t.read(left))
            self.synced = True
        last: MspError | None = None
        for _ in range(self.retries + 1):
            reply = self.matcher.expect(name, request=values)
            self.t.write(frame)
            deadline = self.t.now() + self.timeout
            while not reply.done and (left := deadline - self.t.now()) > 0:
                self.matcher.feed(self.t.read(min(left, _POLL_S)))
            if not reply.done:
                self.matcher.cancel(reply)
                last = NoReply(f"{self.t.name}: no reply to {name} (id {m.id}) within "
                               f"{self.timeout} s")
            elif reply.ok:
                return reply.value
            elif reply.failure == "checksum":
                last = BadChecksum(f"{self.t.name}: {reply.error}")
            elif reply.failure == "refused":
                raise ErrorFrame(f"{self.t.name}: {reply.error}")
            else:
                raise MspError(f"{self.t.name}: {reply.error}")
        raise last


def open_target(spec: str, timeout: float = 0.5, retries: int = 2, eeprom: Path | None = None,
                elf: Path | None = None) -> MspClient:
    """An MSP client for a device path, a pyserial URL (socket://, loop://) or `emu` (the
    firmware ELF under the emulator, its EEPROM in `eeprom`, default the project's image)."""
    if spec == "emu":
        transport = EmulatorTransport(firmware_elf(elf),
                                      eeprom or default_eeprom_path())
        return MspClient(transport, timeout=timeout, retries=retries)
    if "://" not in spec and not Path(spec).exists():
        raise NoSuchPort(f"no such port: {spec} (give a device path, socket://host:port, "
                         f"loop:// or emu)")
    # A device may be a Mega that the open just reset: its bootloader must not see a byte.
    settle = 0.0 if "://" in spec else reset_settle_s()
    return MspClient.open(spec, timeout=timeout, retries=retries, settle_s=settle)


def reset_settle_s() -> float:
    """A reset board's silence: the bootloader's window, then the firmware's boot."""
    p = protocol.load()
    return p.raw["link"]["bootloader_window_ms"] / 1000.0 + p.boot_s
