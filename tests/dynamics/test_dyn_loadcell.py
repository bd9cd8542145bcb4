"""Load-cell sources behind one interface: read() -> (wrench (6,), timestamp)."""

import socket
import sys
import time
import types

import numpy as np
import pytest

from quadhil import _dynamics as dyn
from quadhil.vehicle import loadcell

CAL = np.diag([10.0, 10.0, -20.0, 1.0, 1.0, 0.5])  # volts -> wrench, with a sign flip on z
CAL[0, 1] = 0.3  # a cross-axis term


class Ticks:
    """A clock advanced by hand."""

    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def write_csv(path, rows, header="t,c0,c1,c2,c3,c4,c5"):
    with open(path, "w", encoding="utf-8") as f:
        if header:
            f.write(header + "\n")
        f.write("# recorded on the bench\n")
        for r in rows:
            f.write(",".join(repr(float(v)) for v in r) + "\n")


def test_virtual_load_cell_reads_the_plant():
    plant = dyn.Plant()
    cell = loadcell.VirtualLoadCell(plant)
    for _ in range(20):
        plant.step(np.full(4, 1600.0), 0.008)
    wrench, t = cell.read()
    np.testing.assert_array_equal(wrench, plant.wrench_measured)
    assert t == plant.time
    assert wrench[2] < -10


def test_replay_follows_its_clock(tmp_path):
    rows = [[10.0 + 0.01 * k, k, 0, -k, 0, 0, 0.1 * k] for k in range(5)]
    write_csv(tmp_path / "rec.csv", rows)
    clock = Ticks()
    src = loadcell.ReplaySource(tmp_path / "rec.csv", clock=clock)
    assert src.read()[1] == 10.0
    clock.t = 0.025
    wrench, t = src.read()
    assert t == pytest.approx(10.02)
    np.testing.assert_allclose(wrench, [2, 0, -2, 0, 0, 0.2])
    clock.t = 5.0
    assert src.read()[1] == pytest.approx(10.04)  # holds the last row
    src.close()


def test_replay_volts_with_calibration_and_no_header(tmp_path):
    volts = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    write_csv(tmp_path / "v.csv", [[0.0, *volts]], header=None)
    src = loadcell.ReplaySource(tmp_path / "v.csv", units="volts", calibration=CAL, clock=Ticks())
    np.testing.assert_allclose(src.read()[0], CAL @ volts)


def test_replay_rejects_bad_files(tmp_path):
    write_csv(tmp_path / "short.csv", [[0, 1, 2, 3]])
    with pytest.raises(ValueError, match="7 columns"):
        loadcell.ReplaySource(tmp_path / "short.csv")
    write_csv(tmp_path / "back.csv", [[1.0, *[0] * 6], [0.5, *[0] * 6]])
    with pytest.raises(ValueError, match="non-decreasing"):
        loadcell.ReplaySource(tmp_path / "back.csv")
    write_csv(tmp_path / "empty.csv", [])
    with pytest.raises(ValueError, match="no data"):
        loadcell.ReplaySource(tmp_path / "empty.csv")


def test_tare_averages_and_reports_stability(tmp_path):
    rng = np.random.default_rng(0)
    rest = np.array([0.5, -0.2, 11.77, 0.01, -0.02, 0.003])
    noise = rng.normal(0, 0.05, (400, 6))
    write_csv(tmp_path / "rest.csv", [[0.001 * k, *(rest + noise[k])] for k in range(400)])
    clock = Ticks()
    src = loadcell.ReplaySource(tmp_path / "rest.csv", clock=clock)

    class Stepping:
        """Advances the replay by one sample per read, like a live sensor."""

        def read(self):
            out = src.read()
            clock.t += 0.001
            return out

        def close(self):
            src.close()

    stepping = Stepping()
    result = loadcell.tare(stepping, n=400)
    np.testing.assert_allclose(result.offset, (rest + noise).mean(axis=0), rtol=1e-12)
    np.testing.assert_allclose(result.std, (rest + noise).std(axis=0, ddof=1), rtol=1e-12)
    assert result.n == 400
    tared = loadcell.TaredSource(stepping, result)
    clock.t = 0.0
    np.testing.assert_allclose(tared.read()[0], rest + noise[0] - result.offset)
    tared.close()


def test_tare_times_out_on_a_frozen_source():
    plant = dyn.Plant()
    with pytest.raises(TimeoutError):
        loadcell.tare(loadcell.VirtualLoadCell(plant), n=10, timeout=0.05)
    with pytest.raises(ValueError):
        loadcell.tare(loadcell.VirtualLoadCell(plant), n=1)


def test_udp_line_stream():
    src = loadcell.LineStreamSource("udp://127.0.0.1:0", timeout=0.5)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        tx.sendto(b"1,2,3,4,5,6\n", src.address)
        wrench, t = src.read()
        np.testing.assert_array_equal(wrench, [1, 2, 3, 4, 5, 6])
        tx.sendto(b"7,8,9,10,11,12\ngarbage\n1,2\n13,14,15,16,17,18", src.address)
        time.sleep(0.05)
        wrench, t2 = src.read()
        np.testing.assert_array_equal(wrench, [13, 14, 15, 16, 17, 18])
        assert src.bad_lines == 2
        assert t2 >= t
        wrench, t3 = src.read()  # nothing new: the latest again, same timestamp
        assert t3 == t2
    finally:
        tx.close()
        src.close()


def test_serial_line_stream_in_volts():
    src = loadcell.LineStreamSource("loop://", units="volts", calibration=CAL, timeout=0.5)
    try:
        src._serial.write(b"0.1,0.2,0.3,0.4,0.5,0.6\r\n0.2,0.2,")
        np.testing.assert_allclose(src.read()[0], CAL @ [0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
        src._serial.write(b"0.2,0.2,0.2,0.2\n")  # completes the split line
        np.testing.assert_allclose(src.read()[0], CAL @ np.full(6, 0.2))
    finally:
        src.close()


def test_line_stream_times_out_without_data():
    src = loadcell.LineStreamSource("udp://127.0.0.1:0", timeout=0.05)
    with pytest.raises(TimeoutError):
        src.read()
    src.close()


def test_units_and_calibration_checks():
    with pytest.raises(ValueError, match="calibration"):
        loadcell.LineStreamSource("loop://", units="volts")
    with pytest.raises(ValueError, match="6x6"):
        loadcell.LineStreamSource("loop://", units="volts", calibration=np.eye(5))
    with pytest.raises(ValueError, match="volts"):
        loadcell.LineStreamSource("loop://", calibration=np.eye(6))
    with pytest.raises(ValueError, match="units"):
        loadcell.LineStreamSource("loop://", units="newtons")


def fake_nidaqmx(blocks):
    """A stand-in for the nidaqmx package: each read returns the next block (6 channel lists)."""
    calls = []

    class Task:
        def __init__(self):
            self.ai_channels = types.SimpleNamespace(add_ai_voltage_chan=self._add, channel_names=[])
            self.timing = types.SimpleNamespace(cfg_samp_clk_timing=lambda rate, sample_mode: calls.append(
                ("timing", rate, sample_mode)))
            self.closed = False

        def _add(self, channels, terminal_config, min_val, max_val):
            calls.append(("chan", channels, terminal_config, min_val, max_val))
            self.ai_channels.channel_names = [f"ai{i}" for i in range(6)]

        def start(self):
            calls.append(("start",))

        def read(self, number_of_samples_per_channel, timeout=10.0):
            calls.append(("read", number_of_samples_per_channel))
            return blocks.pop(0)

        def close(self):
            calls.append(("close",))

    constants = types.SimpleNamespace(
        READ_ALL_AVAILABLE=-1,
        AcquisitionType=types.SimpleNamespace(CONTINUOUS="continuous"),
        TerminalConfiguration=types.SimpleNamespace(DEFAULT="default", DIFF="diff"),
    )
    module = types.ModuleType("nidaqmx")
    module.Task = Task
    module.constants = constants
    return module, constants, calls


def test_nidaq_source_with_a_fake_driver(monkeypatch):
    v1 = [[0.1, 0.2], [0.0, 0.1], [0.3, 0.3], [0.0, 0.0], [0.0, 0.5], [0.0, 0.6]]
    blocks = [[[] for _ in range(6)], [[c[0]] for c in v1], [[] for _ in range(6)], v1]
    module, constants, calls = fake_nidaqmx(blocks)
    monkeypatch.setitem(sys.modules, "nidaqmx", module)
    monkeypatch.setitem(sys.modules, "nidaqmx.constants", constants)
    src = loadcell.NidaqSource(CAL, channels="Dev2/ai0:5", rate_hz=2000.0, terminal_config="DIFF")
    assert ("chan", "Dev2/ai0:5", "diff", -10.0, 10.0) in calls
    assert ("timing", 2000.0, "continuous") in calls
    first, t1 = src.read()  # nothing buffered yet: waits for one sample
    np.testing.assert_allclose(first, CAL @ [c[0] for c in v1])
    again, t2 = src.read()  # still nothing new: the latest again
    np.testing.assert_array_equal(again, first)
    assert t2 == t1
    latest, _ = src.read()  # two buffered samples: the newest wins
    np.testing.assert_allclose(latest, CAL @ [c[-1] for c in v1])
    src.close()
    assert calls[-1] == ("close",)


def test_nidaq_source_without_the_package(monkeypatch):
    monkeypatch.setitem(sys.modules, "nidaqmx", None)
    with pytest.raises(ImportError, match="nidaqmx"):
        loadcell.NidaqSource(CAL)
