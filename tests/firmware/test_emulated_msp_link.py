"""MSP framing and flow control as MultiWii 2.4 has them, on the firmware under the emulator:
a burst of requests gets every reply (input waits in the receive ring while the transmit ring
lacks room), a request written a byte at a time with gaps of up to 20 ms is answered, a half
frame a client left behind does not spoil the next client's requests, and a ground tool polling
the radio port beside the HIL stream costs the stream no frame and no latency."""

import pytest

from quadhil import emulator, protocol
from quadhil.board import msp

from msp_frames import hil, request

P = protocol.load()
F_CPU = P.raw["board"]["f_cpu"]
MS = F_CPU // 1000
STEP = F_CPU // P.raw["link"]["hil_rate_hz"]
TIMEOUT_MS = P.raw["link"]["msp_frame_timeout_ms"]
# A ground tool's poll (MultiWiiConf's main loop asks these).
GROUND = ["IDENT", "STATUS", "RAW_IMU", "SERVO", "MOTOR", "RC", "ATTITUDE", "ALTITUDE", "ANALOG",
          "RC_TUNING", "PID", "BOX", "MISC"]


class Link:
    def __init__(self, emu):
        self.emu = emu
        self.parsers = [msp.FrameParser() for _ in range(4)]
        for _ in range(40):  # boot
            emu.step_with_input(STEP, 0, b"")
        emu.uart_read(0)

    def steps(self, n, port=0):
        frames = []
        for _ in range(n):
            self.emu.step(STEP)
            frames += self.parsers[port].feed(self.emu.uart_read(port))
        return frames

    def ask(self, name, port=0):
        self.emu.uart_write(port, request(name))
        frames = [f for f in self.steps(3, port) if f[1] == P[name].id]
        assert len(frames) == 1, frames
        return P[name].out.unpack(frames[0][2]) if frames[0][0] == ">" else "!"


@pytest.fixture
def link(elf, tmp_path):
    with emulator.Emulator(elf, eeprom_path=tmp_path / "eeprom.bin") as emu:
        yield Link(emu)


@pytest.mark.parametrize("repeat", [1, 3])
def test_a_burst_of_requests_gets_every_reply(link, repeat):
    """13 and 39 requests back to back (their replies 2-8 times their size): before, 11 and
    21-22 replies came back and DEBUG[3] counted the rest dropped."""
    names = GROUND * repeat
    link.emu.uart_write(0, b"".join(request(n) for n in names))
    frames = link.steps(15)
    assert [cmd for _, cmd, _ in frames] == [P[n].id for n in names]
    assert link.ask("DEBUG")["debug"][3] == 0  # tx_dropped
    assert link.emu.stats()["uart"][0]["dropped"] == 0


@pytest.mark.parametrize("gap_ms", [4, 10, 20])
def test_a_request_written_a_byte_at_a_time_is_answered(link, gap_ms):
    """Before, gaps over 3 ms dropped the frame (4 ms: 0 of 10 answered)."""
    frame = request("QH_BOARD_INFO")
    answered = 0
    for _ in range(3):
        for b in frame:
            link.emu.uart_write(0, bytes([b]))
            link.emu.step(gap_ms * MS)
        frames = link.steps(2)
        answered += [cmd for _, cmd, _ in frames] == [P["QH_BOARD_INFO"].id]
    assert answered == 3
    assert link.ask("QH_TELEMETRY")["rx_timeout"] == 0


def test_a_gap_past_the_timeout_drops_the_frame_and_counts_it(link):
    frame = request("QH_BOARD_INFO")
    link.emu.uart_write(0, frame[:3])
    link.emu.step((TIMEOUT_MS + 3) * MS)
    link.emu.uart_write(0, frame[3:])
    assert link.steps(2) == []
    assert link.ask("QH_TELEMETRY")["rx_timeout"] == 1


@pytest.mark.parametrize("half", [b"$M<", b"$M<\x40", b"$M<\x20\x35\x01\x02"])
def test_a_half_frame_does_not_spoil_the_next_clients_requests(link, half):
    """A client went away mid-frame; the next one starts at once (within the timeout): the
    frame its requests fall into fails its checksum and the requests are parsed again."""
    link.emu.uart_write(0, half)
    link.emu.step(MS)
    names = ["IDENT", "STATUS", "QH_BOARD_INFO", "PID", "RC", "ATTITUDE", "MOTOR", "ANALOG",
             "IDENT", "STATUS", "DEBUG", "BOX"]
    link.emu.uart_write(0, b"".join(request(n) for n in names))
    frames = link.steps(6)
    assert [cmd for _, cmd, _ in frames] == [P[n].id for n in names]


def test_a_ground_tool_on_the_radio_beside_the_hil_stream(link):
    """The HIL stream on USB (a state and a telemetry request every 8 ms), a ground tool on the
    radio port polling 10 requests every 100 ms: every HIL frame is taken, every request is
    answered, and a HIL frame still reaches the compare registers within 2 ms of its last
    byte whatever the ground tool's phase and the tick's."""
    cfg = link.ask("QH_CONFIG")
    link.emu.uart_write(0, request("QH_SET_CONFIG", **dict(cfg, telemetry_uart=1)))
    link.steps(3)
    emu = link.emu
    usb = msp.FrameParser()
    for i in range(10):
        emu.step_with_input(STEP, 0, hil(i) + (request("QH_ARM", arm=1) if i == 5 else b""))
    emu.uart_read(0)
    poll = b"".join(request(n) for n in GROUND[:10])
    byte_cycles = F_CPU * 11 // P.raw["link"]["baud"]
    sent, answered, latencies, telemetry = 10, 0, [], 0
    for k in range(125):  # 1 s
        if k % 12 == 0:
            emu.uart_write(1, poll)
        if k % 5 == 0:  # 37 us later each time: the measured frames sample the tick's phase
            emu.step(37 * MS // 1000)
        frame = hil(sent % 256, pitch=((k + 1) % 2) * 1000)  # a new state each frame
        before = list(emu.motors_us())
        emu.uart_write(0, frame + request("QH_TELEMETRY"))
        start = emu.cycle
        last_byte = start + len(frame) * byte_cycles
        if k % 5 == 0:  # latency at phases spread over the poll's 12 periods
            while list(emu.motors_us()) == before:
                emu.step(160)
                assert emu.cycle - start < 10 * MS, "no response within 10 ms"
            latencies.append((emu.cycle - last_byte) / F_CPU)
        emu.run_to(start + STEP)
        sent += 1
        telemetry += sum(cmd == P["QH_TELEMETRY"].id for _, cmd, _ in usb.feed(emu.uart_read(0)))
        answered += len(link.parsers[1].feed(emu.uart_read(1)))
    emu.step(3 * STEP)
    telemetry += sum(cmd == P["QH_TELEMETRY"].id for _, cmd, _ in usb.feed(emu.uart_read(0)))
    answered += len(link.parsers[1].feed(emu.uart_read(1)))
    t = link.ask("QH_TELEMETRY")
    assert t["hil_frames"] == sent
    assert t["rx_bad_crc"] == t["rx_bad_size"] == t["rx_timeout"] == 0
    assert telemetry == 125
    assert answered == 10 * 11
    assert max(latencies) <= 0.002, latencies
    print(f"HIL-state latency with the ground tool polling: max {1e3 * max(latencies):.2f} ms "
          f"over {len(latencies)} frames")
