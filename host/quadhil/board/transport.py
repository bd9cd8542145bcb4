"""Opening an MSP target by name: a serial device path, any pyserial URL (socket://, loop://),
or `emu` — the firmware ELF under the in-process emulator, with its EEPROM in a file."""

from __future__ import annotations

from pathlib import Path

from quadhil.board import msp
from quadhil.pio import firmware_elf_path, repo_root

DEFAULT_EMU_EEPROM = Path(".quadhil") / "emu-eeprom.bin"


class EmulatorTransport:
    """MSP over the emulated UART0: reading advances emulated time (1 ms slices), so a request
    gets its reply in bounded emulated time; the timeout is emulated seconds."""

    SLICE_S = 0.001

    def __init__(self, elf: Path, eeprom: Path, boot_s: float = 0.3) -> None:
        from quadhil.emulator import Emulator

        if not elf.exists():
            raise msp.NoSuchPort(f"emu: firmware ELF {elf} not found (run `quadhil build`)")
        eeprom.parent.mkdir(parents=True, exist_ok=True)
        self.name = f"emu:{elf.name}"
        self.emu = Emulator(str(elf), eeprom_path=str(eeprom))
        self.slice = round(self.SLICE_S * self.emu.frequency)
        self.emu.step(round(boot_s * self.emu.frequency))
        self.emu.uart_read(0)

    def write(self, data: bytes) -> None:
        self.emu.uart_write(0, data)

    def read(self, timeout: float) -> bytes:
        out = b""
        for _ in range(max(1, round(timeout / self.SLICE_S))):
            self.emu.step(self.slice)
            out += self.emu.uart_read(0)
            if out:
                return out
        return out

    def close(self) -> None:
        self.emu.close()


def open_target(spec: str, timeout: float = 0.5, retries: int = 2,
                eeprom: Path | None = None) -> msp.MspClient:
    if spec == "emu":
        transport = EmulatorTransport(firmware_elf_path(),
                                      eeprom or repo_root() / DEFAULT_EMU_EEPROM)
        return msp.MspClient(transport, timeout=timeout, retries=retries)
    if "://" not in spec and not Path(spec).exists():
        raise msp.NoSuchPort(f"no such port: {spec} (give a device path, socket://host:port, "
                             f"loop:// or emu)")
    return msp.MspClient.open(spec, timeout=timeout, retries=retries)
