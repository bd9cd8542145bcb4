"""The board firmware's AVR side, run under the emulator in lockstep: boot and board info, the
HIL frame -> OCR latency, the failsafe, EEPROM persistence across a reboot, and the duty cycle
that sets the emulation speed. The portable logic has its own host tests (test_native.py)."""

import pytest

from quadhil import emulator, protocol
from quadhil.board import msp

from msp_frames import hil, request

P = protocol.load()
F_CPU = P.raw["board"]["f_cpu"]
STEP = F_CPU // P.raw["link"]["hil_rate_hz"]  # one 8 ms HIL period, in cycles
MOTOR_MIN = P.raw["board"]["motor_min_us"]
HOVER = P.raw["controller"]["hover_us"]


class Board:
    def __init__(self, emu):
        self.emu = emu
        self.parser = msp.FrameParser()
        self.steps(40)  # boot
        emu.uart_read(0)

    def steps(self, n, data=b""):
        for i in range(n):
            self.emu.step_with_input(STEP, 0, data(i) if callable(data) else data)

    def ask(self, name, **values):
        """One request, its reply decoded: a dict, or "!" for an error frame."""
        self.emu.uart_write(0, request(name, **values))
        self.steps(2)
        frames = [f for f in self.parser.feed(self.emu.uart_read(0)) if f[1] == P[name].id]
        assert len(frames) == 1, frames
        direction, _, payload = frames[0]
        return "!" if direction == "!" else P[name].out.unpack(payload) if P[name].out else {}


@pytest.fixture
def board(elf, tmp_path):
    with emulator.Emulator(elf, eeprom_path=tmp_path / "eeprom.bin") as emu:
        yield Board(emu)


def test_heartbeat_is_the_counter_protocol_toml_names(elf):
    # the emulator's hang detection looks it up by name and silently stays off without it
    with emulator.Emulator(elf) as emu:
        assert emu.stats()["heartbeat"] is not None, P.board["heartbeat_symbol"]
        emu.run_to(F_CPU * P.board["boot_ms"] // 1000)
        before = emu.stats()["heartbeat"]
        emu.step(F_CPU // 10)
        assert abs(emu.stats()["heartbeat"] - before - P.raw["controller"]["tick_hz"] // 10) <= 1


def test_boots_and_identifies(board):
    assert board.ask("IDENT") == {"version": 240, "multitype": P.board["multitype"],
                                  "msp_version": 0, "capability": 0}
    info = board.ask("QH_BOARD_INFO")
    assert info["reset_cause"] & 1  # power-on
    assert info["config_status"] == P.enum("config_status")["defaults_erased"]  # blank EEPROM
    assert info["tick_hz"] == P.raw["controller"]["tick_hz"]
    assert info["stack_free"] > 4096  # RAM stays under half of the 8 KB
    assert board.ask("STATUS")["sensors"] == 0  # no IMU under the emulator, and no hang
    assert board.emu.stats()["resets"] == 0


def test_hil_frame_reaches_the_ocrs_within_2ms_of_its_last_byte(board):
    board.steps(10, lambda i: hil(i) + (request("QH_ARM", arm=1) if i == 5 else b""))
    assert list(board.emu.motors_us()) == [HOVER] * 4
    frame = hil(99, pitch=1000)  # 0.1 rad nose up
    board.emu.uart_write(0, frame)
    start = board.emu.cycle
    byte_cycles = F_CPU * 11 // P.raw["link"]["baud"]  # simavr times a byte as 11 bits
    last_byte = start + len(frame) * byte_cycles
    while list(board.emu.motors_us()) == [HOVER] * 4:
        board.emu.step(160)  # 10 us
        assert board.emu.cycle - start < 10 * F_CPU // 1000, "no response within 10 ms"
    assert (board.emu.cycle - last_byte) / F_CPU <= 0.002
    board.emu.step(1600)  # the four OCR writes take a few microseconds
    m = board.emu.motors_us()
    assert m[0] > HOVER > m[3]  # nose up: rear motor faster, front slower


@pytest.mark.parametrize("port", [1, 2, 3])
def test_the_radio_port_answers_on_each_usart(board, port):
    """Requests on the radio USART the config names (its receive interrupt is hand-written,
    like USART0's) are answered on that USART, a burst longer than one tick's bytes included."""
    cfg = board.ask("QH_CONFIG")
    assert board.ask("QH_SET_CONFIG", **dict(cfg, telemetry_uart=port)) == {}
    board.steps(2)
    ident = P["QH_BOARD_INFO"].id
    board.emu.uart_write(port, request("QH_BOARD_INFO") * 6)
    board.steps(6)
    frames = msp.FrameParser().feed(board.emu.uart_read(port))
    assert [(d, cmd) for d, cmd, _ in frames] == [(">", ident)] * 6
    assert board.emu.stats()["uart"][port]["dropped"] == 0


def test_failsafe_cuts_the_motors_and_needs_a_fresh_state(board):
    board.steps(10, lambda i: hil(i) + (request("QH_ARM", arm=1) if i == 5 else b""))
    assert min(board.emu.motors_us()) > MOTOR_MIN
    failsafe_steps = -(-P.raw["link"]["failsafe_ms"] * 125 // 1000)
    board.steps(failsafe_steps + 1)
    assert list(board.emu.motors_us()) == [MOTOR_MIN] * 4
    t = board.ask("QH_TELEMETRY")
    assert t["flags"] & 0b111 == 0b100  # disarmed, stream inactive, failsafe
    assert t["failsafe_count"] == 1
    assert board.ask("QH_ARM", arm=1) == "!"


def test_gains_persist_across_a_reboot(elf, tmp_path):
    eeprom = tmp_path / "eeprom.bin"
    gains = dict(loop=1, kp=123.5, ki=4.0, kd=7.25, i_limit=33.0, out_limit=222.0)
    with emulator.Emulator(elf, eeprom_path=eeprom) as emu:
        b = Board(emu)
        assert b.ask("QH_SET_GAINS", **gains) == {}
        assert b.ask("EEPROM_WRITE") == {}
    with emulator.Emulator(elf, eeprom_path=eeprom) as emu:
        b = Board(emu)
        assert b.ask("QH_BOARD_INFO")["config_status"] == 0
        assert b.ask("QH_GAINS", loop=1) == gains


def test_bad_frames_are_counted_and_unknown_ids_refused(board):
    good = hil(1)
    bad = good[:-1] + bytes([good[-1] ^ 0xFF])
    board.steps(3, bad + b"garbage $M> " + good)  # a reply header is not a request
    assert board.ask("ALTITUDE") == {"altitude": 0, "vario": 0}
    t = board.ask("QH_TELEMETRY")
    assert t["rx_bad_crc"] == 3
    assert t["hil_frames"] == 3
    board.emu.uart_write(0, msp.encode(99))
    board.steps(2)
    assert ("!", 99, b"") in board.parser.feed(board.emu.uart_read(0))


def test_duty_cycle_leaves_room_for_20x_real_time(board):
    """Streaming HIL states in position mode, the CPU must sleep >= 86 % of the time: the
    emulator's speed follows the duty cycle, and 20x real time with a Python peer needs a duty
    of about 11-14 %."""
    board.steps(10, lambda i: hil(i) + (request("QH_ARM", arm=1) if i == 5 else b""))
    board.steps(1, request("QH_SETPOINT", mode=1, x=500, y=-300, z=-1000, yaw=1000, roll=0,
                           pitch=0) + hil(11))
    s0 = board.emu.stats()
    board.steps(250, lambda i: hil(i))
    s1 = board.emu.stats()
    duty = 1 - (s1["sleep_cycles"] - s0["sleep_cycles"]) / (s1["cycles"] - s0["cycles"])
    assert duty <= 0.14, f"duty cycle {duty:.1%}"
