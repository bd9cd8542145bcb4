"""The paper's free-flight (mocap) configuration in the emulated loop: roll, pitch and the body
rates from the board's own MPU-6050 and filter, position and yaw telemetered by the host.
LockstepRun(source="mocap") configures the board with QH_SET_CONFIG during boot and verifies it;
the mocap runs must settle within the HIL acceptance bounds widened by at most 2x."""

import json

import numpy as np
import pytest

from quadhil.analysis import metrics
from quadhil import protocol, scenario
from quadhil.cli import main as cli_main
from quadhil.loop.lockstep import LockstepRun
from quadhil.vehicle.sensors import ImuModel

P = protocol.load()
SOURCES = P.enum("source")


def imu():
    return ImuModel(noise_gyro=0.005, noise_acc=0.05, seed=1)


def test_mocap_hover_holds_within_10cm_for_10s(elf, tmp_path):
    log = tmp_path / "hover.csv"
    result = LockstepRun(elf, scenario.hover(10.0), log, source="mocap", imu=imu()).run()
    assert result.telemetry["source"] == SOURCES["mocap"]
    assert result.emulator["mpu6050_reads"] >= 250 * 10
    # The source switch writes the EEPROM (~19 ms busy) while HIL frames keep arriving: the
    # receive ring holds them, no frame is lost or cut
    rx = ("rx_bad_crc", "rx_bad_size", "rx_bad_value", "rx_timeout")
    assert {k: result.telemetry[k] for k in rx} == dict.fromkeys(rx, 0)
    for col in ("x_m", "y_m", "z_m"):
        t, y = metrics.load_trace(log, value_col=col)
        assert t[-1] >= 9.99
        assert np.max(np.abs(y)) <= 0.10, f"{col} strayed {np.max(np.abs(y)):.3f} m"
    meta = json.loads(log.with_suffix(".json").read_text())
    assert meta["source"] == "mocap"
    assert meta["config_before"]["source"] == SOURCES["hil"]        # a fresh board's default
    assert meta["config"] == {**meta["config_before"], "source": SOURCES["mocap"]}


def test_mocap_x_step_settles_within_10cm_by_10s(elf, tmp_path):
    sc = scenario.step("x")
    lead = sc.schedule[1][0]
    log = tmp_path / "x.csv"
    result = LockstepRun(elf, sc, log, source="mocap", imu=imu()).run()
    assert result.telemetry["source"] == SOURCES["mocap"]
    t, y = metrics.load_trace(log, value_col="x_m")
    sel = t >= lead + 10.0
    assert sel.any()
    assert np.max(np.abs(y[sel] - sc.step_size)) <= 0.10
    assert y.max() >= 0.5 * sc.step_size        # it flew there


def test_hil_source_is_written_and_verified_too(elf, tmp_path):
    log = tmp_path / "hil.csv"
    result = LockstepRun(elf, scenario.hover(0.5), log, source="hil").run()
    assert result.telemetry["source"] == SOURCES["hil"]
    meta = json.loads(log.with_suffix(".json").read_text())
    assert meta["config"]["source"] == SOURCES["hil"] and meta["imu"] is None


def test_bad_source_options_are_refused(elf, tmp_path):
    with pytest.raises(ValueError, match="source"):
        LockstepRun(elf, scenario.hover(0.5), tmp_path / "a.csv", source="gps")
    with pytest.raises(ValueError, match="setpoint_source"):
        LockstepRun(elf, scenario.hover(0.5), tmp_path / "b.csv", setpoint_source="joystick")
    with pytest.raises(ValueError, match="arm"):
        LockstepRun(elf, scenario.hover(0.5), tmp_path / "c.csv", arm="later")


def test_step_x_compares_hil_and_mocap(elf, tmp_path, capsys):
    """Issue 8 item 6: the same x step in both configurations, RMSE and R between the traces.
    With the onboard attitude estimator the mocap run agrees with the HIL run to R >= 0.98
    (measured 0.989, RMSE 0.029 m, each onset found from the step command on; the float
    complementary filter gave 0.924, 0.069 m)."""
    code = cli_main(["step", "x", "--source", "hil,mocap", "--imu-noise", "0.005,0.05",
                     "--seed", "1", "--factory", "--elf", str(elf), "--out", str(tmp_path),
                     "--json"])
    assert code == 0
    s = json.loads(capsys.readouterr().out)
    assert s["sources"] == ["hil", "mocap"]
    assert {k: v["source"] for k, v in s["runs"].items()} == {"hil": "hil", "mocap": "mocap"}
    c = s["comparison"]["mocap_vs_hil"]
    assert c["r"] >= 0.98
    assert 0 < c["rmse"] < 0.04
    assert (tmp_path / "step-x-hil-mocap.png").stat().st_size > 10_000
    for run in s["runs"].values():
        assert abs(run["final_error_m"]) <= 0.10


def test_bad_source_list_is_a_usage_error(elf, tmp_path, capsys):
    code = cli_main(["step", "x", "--source", "hil,gps", "--elf", str(elf), "--out",
                     str(tmp_path)])
    assert code == 2
    assert "--source" in capsys.readouterr().err
