"""The free-running board for a command line (`quadhil emu`): Emulator.serve() with its
endpoints printed, until Ctrl-C, SIGTERM or a set duration."""

from __future__ import annotations

import os
import signal
import sys
import threading
from typing import Callable

from quadhil.emulator.binding import FirmwareCrash
from quadhil.emulator.board import Emulator


def endpoint_lines(info: dict) -> list[str]:
    """The lines `quadhil emu` prints: "pty: /dev/pts/N", "tcp: 127.0.0.1:PORT"."""
    lines = []
    if info.get("pty"):
        lines.append(f"pty: {info['pty']}")
    if info.get("pty_link"):
        lines.append(f"pty link: {info['pty_link']}")
    if info.get("tcp"):
        lines.append(f"tcp: {info['tcp'][0]}:{info['tcp'][1]}")
    return lines


def serve_cli(elf_path: str | os.PathLike, *, pty: bool = True, tcp_port: int | None = None,
              bind: str = "127.0.0.1", realtime_factor: float = 1.0,
              duration: float | None = None, pty_link: str | os.PathLike | None = None,
              out=None, on_slice: Callable[["Emulator"], None] | None = None,
              slice_s: float = 0.05, **emulator_kwargs) -> int:
    """Free-run the firmware for a command line: print the endpoints, serve until Ctrl-C,
    SIGTERM or duration, clean up. Returns the exit status (1 when the firmware faults)."""
    out = out or sys.stdout
    with Emulator(elf_path, **emulator_kwargs) as emu:
        def ready(info):
            for line in endpoint_lines(info):
                print(line, file=out, flush=True)

        main = threading.current_thread() is threading.main_thread()
        old = signal.signal(signal.SIGTERM, lambda *_: emu.stop()) if main else None
        try:
            emu.serve(pty=pty, tcp_port=tcp_port, bind=bind, realtime_factor=realtime_factor,
                      duration=duration, on_ready=ready, pty_link=pty_link,
                      on_slice=on_slice, slice_s=slice_s)
        except KeyboardInterrupt:
            pass
        except FirmwareCrash as e:
            print(f"error: {e}", file=sys.stderr)
            return 1
        finally:
            if main:
                signal.signal(signal.SIGTERM, old)
    return 0
