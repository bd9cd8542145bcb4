"""The board's exact firmware ELF under simavr: deterministic lockstep for the closed loop, or
free-running at real time behind a pty and a TCP port for ordinary serial tools.

Wraps libquademu (emulator/, C on libsimavr) with ctypes (binding.py). Lockstep: the host owns
time; every call advances the emulated ATmega2560 to an exact cycle, so the same inputs give the
same bytes and motor pulses on every run (board.py). bridge.py serves it to a command line.
"""

from quadhil.emulator.binding import (BOOTLOADER_HEX, EEPROM_BYTES, F_CPU, FAULT_KINDS, MOTORS, MPU6050_ADDR,
                                      MS5611_ADDR,
                                      RC_CHANNELS, UARTS, EmulatorError, FirmwareCrash,
                                      default_motor_outputs, library_path)
from quadhil.emulator.board import Emulator
from quadhil.emulator.bridge import endpoint_lines, serve_cli

__all__ = ["BOOTLOADER_HEX", "EEPROM_BYTES", "F_CPU", "FAULT_KINDS", "MOTORS", "MPU6050_ADDR", "MS5611_ADDR",
           "RC_CHANNELS",
           "UARTS", "Emulator", "EmulatorError", "FirmwareCrash", "default_motor_outputs",
           "endpoint_lines", "library_path", "serve_cli"]
