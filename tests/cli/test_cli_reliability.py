"""The bad inputs a probe of the command line found, each refused before any work with exit 2
and one line that names the option and what it accepts (or the file and what is wrong with
it): no traceback, no codec error without a file name, no run that never ends."""

import pytest

from quadhil.cli import main

PNG = b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\xff\xfe\x00"


@pytest.fixture
def d(tmp_path):
    (tmp_path / "folder").mkdir()
    (tmp_path / "image.png").write_bytes(PNG)
    (tmp_path / "ee8k.bin").write_bytes(b"\xff" * 8192)
    (tmp_path / "ok.csv").write_text("t_s,pitch_rad\n0,0\n1,0.1\n")
    return tmp_path


@pytest.mark.parametrize("argv, needle", [
    (["sim", "--size", "inf"], "--size must be a finite number, got inf"),
    (["sim", "--axis", "yaw", "--size", "1e308"],
     "--size must be within +-187.741 deg for yaw (the setpoint's wire range)"),
    (["hil", "--target", "/dev/ttyNOPE", "--loadcell", "udp://127.0.0.1:0", "--size", "2"],
     "--size: a hover has no step"),
    (["pid", "set", "pitch", "kp=1e39"], "pitch.kp = 1e+39 is outside the firmware's range"),
    (["sim", "--elf", "/etc/passwd"], "--elf: /etc/passwd is not an ELF file"),
    (["sim", "--elf", "{d}/folder"], "--elf: cannot read {d}/folder: a folder"),
    (["sim", "--out", "{d}/image.png/sub"], "--out: cannot use {d}/image.png/sub: Not a directory"),
    (["compare", "{d}/folder", "{d}/ok.csv", "--axis", "pitch"],
     "A: cannot read {d}/folder: a folder"),
    (["step", "z", "--reference", "{d}/folder"], "--reference: cannot read {d}/folder: a folder"),
    (["sim", "--eeprom", "{d}/ee8k.bin"], "--eeprom: {d}/ee8k.bin holds 8192 bytes"),
    (["pid", "get", "--eeprom", "{d}/ee8k.bin"], "--eeprom: {d}/ee8k.bin holds 8192 bytes"),
    (["sim", "--size", "nan"], "--size must be a finite number, got nan"),
    (["sim", "--window", "nan"], "--window must be > 0 s, got nan"),
    (["sim", "--latency", "nan"], "--latency must be in [0, 1] s, got nan"),
    (["sim", "--window", "-5"], "--window must be > 0 s, got -5"),
    (["sim", "--window", "1e9"], "--window must be <= 3600 s (an hour of emulated flight)"),
    (["sim", "--latency", "1e9"], "--latency must be in [0, 1] s, got 1e9"),
    (["pid", "get", "--timeout", "-1"], "--timeout must be in (0, 60] s, got -1"),
    (["pid", "get", "--timeout", "nan"], "--timeout must be in (0, 60] s, got nan"),
    (["pid", "get", "--target", "socket://127.0.0.1:99999"],
     "a port 1-65535, got '127.0.0.1:99999'"),
    (["view", "--duration", "1e9"], "--duration must be in (0, 86400] s"),
    (["sim", "--schedule", "{d}/image.png"], "{d}/image.png: not a text CSV file"),
    (["step", "pitch", "--reference", "{d}/image.png"], "{d}/image.png: not a text CSV file"),
    (["sim", "--gains", "{d}/image.png"], "--gains {d}/image.png: not a JSON gain file"),
    (["pid", "load", "{d}/image.png"], "{d}/image.png: not a JSON gain file"),
    (["compare", "{d}/image.png", "{d}/ok.csv", "--axis", "pitch"],
     "{d}/image.png: not a text CSV file"),
    (["traj", "upload", "{d}/image.png"], "{d}/image.png: not a text CSV file"),
    (["hil", "--target", "/dev/ttyNOPE", "--loadcell", "replay:{d}/image.png"],
     "--loadcell replay:{d}/image.png:"),
])
def test_a_probed_bad_input_is_one_clear_line(argv, needle, d, capsys):
    assert main([a.format(d=d) for a in argv] + (["--out", str(d / "o")] if argv[0] in (
        "sim", "step") and "--out" not in argv else [])) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("quadhil: error: "), err
    assert needle.format(d=d) in err
    assert "codec" not in err or str(d) in err
    assert not (d / "o").exists()               # refused before any run
