"""The quadhil command line: the emulated run, gains on the emulator target, errors and exit
codes."""

import json

import pytest

from quadhil.cli import main
from quadhil.pio import firmware_elf_path


def test_sim_writes_log_sidecar_plot_and_metrics(tmp_path, capsys):
    code = main(["sim", "--axis", "pitch", "--window", "1.5", "--out", str(tmp_path), "--json"])
    assert code == 0
    s = json.loads(capsys.readouterr().out)
    assert s["axis"] == "pitch" and s["uart0"]["dropped"] == 0
    for suffix in (".csv", ".json", ".png"):
        assert (tmp_path / f"step-pitch{suffix}").stat().st_size > 1000
    meta = json.loads((tmp_path / "step-pitch.json").read_text())
    # 1 s hover, the 1.5 s window and the 1 s tail at 125 Hz
    assert meta["firmware_sha256"] and meta["rows"] == 438 and meta["seed"] == 0


def test_pid_set_save_survives_a_new_emulator(tmp_path, capsys):
    ee = str(tmp_path / "ee.bin")
    assert main(["pid", "set", "yaw", "kp=123.5", "ki=7", "--save", "--eeprom", ee]) == 0
    capsys.readouterr()
    assert main(["pid", "get", "--json", "--eeprom", ee]) == 0
    gains = json.loads(capsys.readouterr().out)["loops"]
    assert gains["yaw"]["kp"] == pytest.approx(123.5) and gains["yaw"]["ki"] == pytest.approx(7)
    assert main(["pid", "get", "--json", "--eeprom", str(tmp_path / "fresh.bin")]) == 0
    assert json.loads(capsys.readouterr().out)["loops"]["yaw"]["kp"] != pytest.approx(123.5)


def test_pid_set_unsaved_is_lost_with_the_board(tmp_path, capsys):
    ee = str(tmp_path / "ee.bin")
    assert main(["pid", "set", "roll", "kd=3", "--eeprom", ee]) == 0
    assert "not saved: the emulated board powers off" in capsys.readouterr().err
    assert main(["pid", "get", "--json", "--eeprom", ee]) == 0
    assert json.loads(capsys.readouterr().out)["loops"]["roll"]["kd"] != pytest.approx(3)


def test_a_gain_outside_the_firmware_range_is_refused_before_the_board(tmp_path, capsys):
    ee = tmp_path / "e.bin"
    assert main(["pid", "set", "roll", "kp=-5", "--eeprom", str(ee)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "roll.kp = -5.0 is outside the firmware's range [0, 3000]" in err
    assert not ee.exists()          # the emulated board was never started


@pytest.mark.parametrize("argv, needle", [
    (["pid", "set", "roll", "kq=1"], "unknown gain"),
    (["pid", "set", "wing", "kp=1"], "unknown loop"),
    (["sim", "--param", "kx"], "NAME=NUMBER"),
    (["sim", "--param", "kw=1", "--window", "0.1"], "unknown plant parameter"),
    (["sim", "--wind", "1,2"], "3 comma-separated"),
    (["sim", "--drop", "1.5"], "--drop"),
    (["sim", "--elf", "/nonexistent.elf"], "not found"),
    (["emu", "--bind", "0.0.0.0"], "--allow-remote"),
])
def test_bad_input_is_named(argv, needle, tmp_path, capsys):
    code = main(argv + (["--out", str(tmp_path)] if argv[0] == "sim" else []))
    assert code != 0
    assert needle in capsys.readouterr().err


def test_firmware_is_built():
    assert firmware_elf_path().exists()


def test_config_set_save_and_read_back_on_the_emulated_board(tmp_path, capsys):
    ee = str(tmp_path / "ee.bin")
    assert main(["config", "set", "source=mocap", "failsafe_ms=150", "--save", "--eeprom", ee]) == 0
    capsys.readouterr()
    assert main(["config", "get", "--json", "--eeprom", ee]) == 0
    cfg = json.loads(capsys.readouterr().out)
    assert cfg["source"] == "mocap" and cfg["failsafe_ms"] == 150


@pytest.mark.parametrize("item, needle", [("source=bogus", "must be one of"),
                                          ("colour=red", "NAME one of"),
                                          ("failsafe_ms=fast", "whole number")])
def test_config_bad_values_are_named(item, needle, tmp_path, capsys):
    assert main(["config", "set", item, "--eeprom", str(tmp_path / "e.bin")]) == 2
    assert needle in capsys.readouterr().err


def test_trajectory_upload_save_download_round_trip(tmp_path, capsys):
    wp = tmp_path / "wp.csv"
    wp.write_text("t_s,x_m,y_m,z_m,yaw_deg,interp\n0,0,0,-0.5,0,linear\n2.5,1,0.5,-1,45,step\n")
    ee = str(tmp_path / "ee.bin")
    assert main(["traj", "upload", str(wp), "--save", "--eeprom", ee]) == 0
    capsys.readouterr()
    assert main(["traj", "download", "--eeprom", ee]) == 0
    rows = capsys.readouterr().out.strip().splitlines()
    assert rows[1:] == ["0,0,0,-0.5,0.00,linear", "2.5,1,0.5,-1,45.00,step"]


def test_trajectory_bad_csv_names_the_line(tmp_path, capsys):
    wp = tmp_path / "wp.csv"
    wp.write_text("t_s,x_m,y_m,z_m,yaw_deg\n0,0,0,-0.5,0\n1,zero,0,0,0\n")
    assert main(["traj", "upload", str(wp), "--eeprom", str(tmp_path / "e.bin")]) == 2
    assert "line 3" in capsys.readouterr().err
