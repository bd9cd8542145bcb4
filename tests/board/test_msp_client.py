"""MSP client against a scripted peer: framing, parsing across chunk boundaries, errors."""

import time

import pytest

from quadhil.board import msp
from quadhil.board.client import MspClient
from quadhil import protocol


def test_encode_matches_multiwii_checksum():
    # $M< size=0 cmd=100 crc=100: the IDENT request every MultiWii tool sends.
    assert msp.encode(100) == b"$M<\x00\x64\x64"


def test_parser_handles_garbage_and_split_frames():
    p = msp.FrameParser()
    frame = msp.encode(108, b"\x01\x00\x02\x00\x03\x00", b">")
    data = b"\x00garbage$" + frame + frame
    out = []
    for i in range(0, len(data), 3):
        out += p.feed(data[i:i + 3])
    assert out == [(">", 108, b"\x01\x00\x02\x00\x03\x00")] * 2


def test_parser_counts_bad_checksum():
    p = msp.FrameParser()
    bad = bytearray(msp.encode(101, b"\x05", b">"))
    bad[-1] ^= 0xFF
    assert p.feed(bytes(bad)) == [("bad", 101, b"")]
    assert p.bad_checksums == 1


class ScriptedPeer:
    """Replies with a fixed byte string to each write."""

    name = "scripted"

    def __init__(self, replies):
        self.replies = list(replies)
        self.pending = b""
        self.writes = []

    def write(self, data):
        self.writes.append(data)
        if self.replies:
            self.pending += self.replies.pop(0)

    def read(self, timeout):
        out, self.pending = self.pending, b""
        return out

    def now(self):
        return time.monotonic()

    def close(self):
        pass


def test_request_decodes_reply_with_layout():
    lay = protocol.load()["ATTITUDE"].out
    reply = msp.encode(108, lay.pack({"roll": -15, "pitch": 150, "heading": 30}), b">")
    c = MspClient(ScriptedPeer([reply]))
    assert c.request("ATTITUDE") == {"roll": -15, "pitch": 150, "heading": 30}


def gains_reply(loop, kp):
    m = protocol.load()["QH_GAINS"]
    values = {"loop": loop, "kp": kp, "ki": 1.0, "kd": 2.0, "i_limit": 3.0, "out_limit": 4.0}
    return msp.encode(m.id, m.out.pack(values), b">")


def test_a_reply_for_another_loop_is_not_taken_for_the_one_asked():
    # a second client on a shared link asked for pos_x: its reply arrives first
    c = MspClient(ScriptedPeer([gains_reply(4, 0.18) + gains_reply(1, 123.0)]))
    assert c.request("QH_GAINS", {"loop": 1})["kp"] == 123.0
    assert [(cmd, payload[0]) for _, cmd, payload in c.matcher.unmatched] == [(53, 4)]


def test_only_another_loops_reply_is_no_reply():
    c = MspClient(ScriptedPeer([gains_reply(4, 0.18)]), timeout=0.05, retries=0)
    with pytest.raises(msp.NoReply, match="QH_GAINS"):
        c.request("QH_GAINS", {"loop": 1})


def test_error_frame_raises():
    c = MspClient(ScriptedPeer([msp.encode(52, b"", b"!")]))
    with pytest.raises(msp.ErrorFrame, match="QH_ARM"):
        c.request("QH_ARM", {"arm": 1})


def test_no_reply_retries_then_raises():
    peer = ScriptedPeer([])
    c = MspClient(peer, timeout=0.05, retries=2)
    with pytest.raises(msp.NoReply, match="IDENT"):
        c.request("IDENT")
    assert len(peer.writes) == 3


def test_bad_checksum_then_good_reply_recovers():
    good = msp.encode(101, protocol.load()["STATUS"].out.pack(
        {"cycle_time": 800, "i2c_errors": 0, "sensors": 0, "flags": 1, "profile": 0}), b">")
    bad = bytearray(good)
    bad[-1] ^= 1
    c = MspClient(ScriptedPeer([bytes(bad), good]), timeout=0.05)
    assert c.request("STATUS")["cycle_time"] == 800


def test_no_such_port_is_clear():
    with pytest.raises(msp.NoSuchPort, match="/dev/ttyNOPE"):
        MspClient.open("/dev/ttyNOPE")


def test_loop_url_echo_is_not_a_reply():
    # loop:// echoes our own request ($M<), which must not be taken for the reply.
    with MspClient.open("loop://", timeout=0.05, retries=0) as c:
        with pytest.raises(msp.NoReply):
            c.request("IDENT")


def test_a_port_that_goes_away_is_a_lost_link_not_a_serial_traceback():
    """An unplugged adapter or a stopped emulator raises SerialException / OSError (EIO, EPIPE)
    inside pyserial; the conversation reports it as LinkLost, an MspError (exit 3)."""
    import serial

    from quadhil.board.transport import SerialTransport

    t = SerialTransport("loop://")

    def gone(*_):
        raise serial.SerialException("write failed: [Errno 5] Input/output error")
    t.port.write = gone
    t.port.read = gone
    with pytest.raises(msp.LinkLost, match="loop://: link lost"):
        t.write(b"$M<")
    with pytest.raises(msp.LinkLost):
        MspClient(t, timeout=0.05, retries=0).request("IDENT")
    t.port.write = t.port.read = lambda *_: (_ for _ in ()).throw(OSError(32, "Broken pipe"))
    with pytest.raises(msp.LinkLost, match="Broken pipe"):
        t.write(b"x")
