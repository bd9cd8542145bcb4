"""docs/hardware.md stays true: its wiring table matches protocol.toml and the firmware, and every
load-cell format it describes is parsed from its own example by the code that reads it."""

import re
import socket
from pathlib import Path

import numpy as np
import pytest

from quadhil import protocol
from quadhil.cli import hil, main
from quadhil.cli.errors import CliError
from quadhil.cli.values import LoadCell
from quadhil.vehicle import loadcell

ROOT = Path(__file__).resolve().parents[2]
DOC = (ROOT / "docs" / "hardware.md").read_text()
P = protocol.load()
# The Mega 2560's timer outputs on its header (the board's pin map)
MEGA_TIMER_PINS = {"3A": 5, "3B": 2, "3C": 3, "4A": 6, "4B": 7, "4C": 8}
MEGA_PORT_PINS = {"L0": 49, "L1": 48, "L2": 47}     # PL0..PL2: ICP4, ICP5, T5


def example(name: str) -> str:
    m = re.search(rf"<!-- example: {name} -->\n```\w*\n(.*?)```", DOC, re.S)
    assert m, f"docs/hardware.md has no example {name}"
    return m.group(1)


def wiring() -> dict[str, str]:
    """The wiring table: what -> its pin(s) column."""
    section = DOC.split("## Wiring", 1)[1].split("\n## ", 1)[0]
    rows = [r.split("|")[1:-1] for r in section.splitlines() if r.startswith("| ")]
    return {what.strip(): pins.strip() + " " + notes.strip() for what, pins, notes in rows[1:]}


def test_the_wiring_table_matches_the_protocol_and_the_firmware():
    table = wiring()
    board = P.board
    for n, output in enumerate(board["motor_outputs"], 1):
        row = next(v for k, v in table.items() if k.startswith(f"ESC motor {n} "))
        assert row.split()[0] == str(MEGA_TIMER_PINS[output]), (n, row)
        assert f"OC{output}" in row
    assert table["PPM receiver (sum signal)"].split()[0] == str(MEGA_PORT_PINS[P.raw["rc"]["pin"]])
    baud = str(P.raw["link"]["baud"])
    assert baud in table["host link (MSP)"] and baud in table["telemetry radio (MSP)"]
    assert f"Serial{board['telemetry_uart']}" in table["telemetry radio (MSP)"]
    imu_address = re.search(r"kAddress = (0x[0-9A-Fa-f]+)",
                            (ROOT / "firmware" / "src" / "imu.cpp").read_text()).group(1)
    assert imu_address in table["MPU-6050 SDA / SCL"]
    baro_address = re.search(r"kAddress = (0x[0-9A-Fa-f]+)",
                             (ROOT / "firmware" / "src" / "baro.cpp").read_text()).group(1)
    assert baro_address in table["MS5611 SDA / SCL"]
    assert table["MS5611 SDA / SCL"].split()[:3] == table["MPU-6050 SDA / SCL"].split()[:3]
    battery = table["battery divider"]
    assert battery.startswith(f"A{board['vbat_adc']} ")
    assert f"{board['vbat_r_top_ohm'] // 1000} kOhm" in battery
    assert f"{board['vbat_r_bottom_ohm'] // 1000} kOhm" in battery
    ratio = (board["vbat_r_top_ohm"] + board["vbat_r_bottom_ohm"]) / board["vbat_r_bottom_ohm"]
    assert f"{ratio:.1f}:1" in battery and f"{16.8 / ratio:.1f} V" in battery


def test_the_udp_line_example_is_one_reading():
    line = example("udp-line")
    cell = loadcell.LineStreamSource("udp://127.0.0.1:0")
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.sendto(line.encode(), cell.address)
        wrench, _ = cell.read()
    finally:
        cell.close()
    assert cell.bad_lines == 0
    np.testing.assert_array_equal(wrench, [float(v) for v in line.strip().split(",")])
    assert wrench[2] == pytest.approx(-1.2 * 9.80665, abs=0.01)   # hover thrust: -m g


def write(tmp_path, name, text) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_the_replay_csv_example(tmp_path):
    src = loadcell.ReplaySource(write(tmp_path, "rec.csv", example("replay-csv")))
    np.testing.assert_array_equal(src.t, [0.0, 0.001, 0.002])
    np.testing.assert_array_equal(src.wrench[1], [0.02, -0.01, -11.76, 0.002, -0.001, 0.0002])


def test_the_run_log_example_replays_its_wrench_columns(tmp_path, capsys):
    path = write(tmp_path, "run.csv", example("replay-run-log"))
    src = loadcell.ReplaySource(path)
    np.testing.assert_array_equal(src.t, [0.0, 0.008])
    np.testing.assert_array_equal(src.wrench[1], [0.1, 0.0, -11.80, 0.0, 0.001, 0.0])
    # the CLI takes it and goes on to the board (absent: exit 3, not a refused file)
    assert main(["hil", "--target", "/dev/ttyNOPE", "--loadcell", f"replay:{path}", "--yes",
                 "--out", str(tmp_path / "o")]) == 3
    assert "ttyNOPE" in capsys.readouterr().err


@pytest.mark.parametrize("text", ["t_s,pitch_rad,sp_pitch_rad\n0,0,0\n",
                                  "t,fx,fy,fz\n0,1,2,3\n", "0,1,2,3,4,5\n",
                                  "t_s,fx_N,fy_N,fz_N,mx_Nm,my_Nm,m1_us,m2_us\n0,1,2,3,4,5,6,7\n"])
def test_any_other_layout_is_one_line_exit_2_naming_the_columns(text, tmp_path, capsys):
    path = write(tmp_path, "wrong.csv", text)
    assert main(["hil", "--target", "/dev/ttyNOPE", "--loadcell", f"replay:{path}", "--yes",
                 "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "7 columns" in err and "fx_N,fy_N,fz_N" in err, err
    assert str(path) in err


def test_the_nidaq_example_names_six_channels(tmp_path, monkeypatch):
    spec = example("nidaq").strip()
    assert LoadCell("--loadcell")(spec) == spec
    with pytest.raises(CliError, match="--calibration"):
        hil.open_loadcell(spec, None)
    opened = {}

    class Nidaq:
        def __init__(self, calibration, channels):
            opened.update(calibration=calibration, channels=channels)

    monkeypatch.setattr(loadcell, "NidaqSource", Nidaq)
    hil.open_loadcell(spec, str(write(tmp_path, "cal.csv", example("calibration"))))
    assert opened["channels"] == "Dev1/ai0:5"
    device, first, last = re.fullmatch(r"(\w+)/ai(\d+):(\d+)", opened["channels"]).groups()
    listed = re.search(r"`nidaq:([^`]+)` names the same six", DOC).group(1).split(",")
    assert listed == [f"{device}/ai{i}" for i in range(int(first), int(last) + 1)]
    assert opened["calibration"].shape == (6, 6)


def test_the_calibration_example_turns_volts_into_the_wrench(tmp_path):
    cal = write(tmp_path, "cal.csv", example("calibration"))
    volts = [0.1, -0.2, 0.6, 0.01, -0.02, 0.04]
    rec = write(tmp_path, "volts.csv", "0.0," + ",".join(map(str, volts)) + "\n")
    src = hil.open_loadcell(f"replay:{rec}", str(cal))
    wrench, _ = src.read()
    matrix = np.loadtxt(cal, delimiter=",")
    np.testing.assert_allclose(wrench, matrix @ volts)
    np.testing.assert_allclose(wrench, [1.0, -2.0, -12.0, 0.005, -0.01, 0.01])


def test_a_real_run_log_replays(tmp_path):
    from quadhil.loop import runlog
    log = runlog.RunLog(tmp_path / "run.csv", {"kind": "test"})
    wrench = runlog.COLUMNS.index("fx_N")
    for k in range(3):
        row = [None] * len(runlog.COLUMNS)      # firmware columns stay empty, as between polls
        row[0] = 0.008 * k
        row[wrench:wrench + 6] = [0.1 * k, 0, -11.77, 0, 0.01 * k, 0]
        log.row(row)
    log.close()
    src = loadcell.ReplaySource(log.path)
    np.testing.assert_allclose(src.t, [0, 0.008, 0.016])
    np.testing.assert_allclose(src.wrench[2], [0.2, 0, -11.77, 0, 0.02, 0])
