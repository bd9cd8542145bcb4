"""Debug aids: a VCD trace of the motor pins and UART TX, and avr-gdb on simavr's GDB server."""

import socket
import subprocess
import threading


from emu_helpers import MS, exchange, run_ms
from quadhil.emulator import Emulator


def test_vcd_trace(fw, tmp_path):
    path = tmp_path / "trace.vcd"
    with Emulator(fw["echo"], vcd_path=path) as emu:     # default: motors 1-4 and uart0_tx
        run_ms(emu, 20)
        assert exchange(emu, 0, b"AB") == b"AB"
    text = path.read_text()
    header, _, body = text.partition("$enddefinitions $end")
    for name in ("motor1", "motor2", "motor3", "motor4", "uart0_tx"):
        assert f" {name} $end" in header
    assert "b01000001 " in body and "b01000010 " in body      # 'A' and 'B' sent by the AVR
    assert body.count("\n#") > 100                            # 400 Hz edges on four pins


def test_vcd_port_pins(fw, tmp_path):
    path = tmp_path / "trace.vcd"
    with Emulator(fw["echo"], vcd_path=path, vcd_signals=["PE5", "uart1_rx"]) as emu:
        run_ms(emu, 10)
    assert " PE5 $end" in path.read_text()


def test_gdb_breakpoint(fw):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    emu = Emulator(fw["echo"], gdb_port=port)        # starts halted, waiting for the debugger
    done = threading.Event()
    t = threading.Thread(target=lambda: (emu.run_to(20 * MS), done.set()))
    t.start()
    out = subprocess.run(
        ["avr-gdb", "-batch", "-nx", str(fw["echo"]), "-ex", f"target remote 127.0.0.1:{port}",
         "-ex", "break __vector_21", "-ex", "continue", "-ex", "continue",
         "-ex", "print (unsigned long)qh_tick_count", "-ex", "delete", "-ex", "detach"],
        capture_output=True, text=True, timeout=20).stdout
    t.join(10)
    assert done.is_set()
    assert "Breakpoint 1, " in out and "$1 = 1" in out      # stopped in the tick ISR, twice
    assert emu.stats()["heartbeat"] >= 19                    # and ran on after the detach
    emu.close()
