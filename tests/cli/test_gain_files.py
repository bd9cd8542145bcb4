"""One emulated board whose gains every command flies: `pid set --save` then `step` flies the
saved gains; gain files round-trip bit-exactly; --gains and --factory fly what they say; a run
never modifies the EEPROM image it started from; bad gain files are refused before the board."""

import hashlib
import json

import numpy as np
import pytest

from quadhil import scenario
from quadhil.board import gain_file, image
from quadhil.board.gains import GAIN_KEYS, LOOPS, default_gains
from quadhil.cli import main
from quadhil.loop.live import LiveChannel
from quadhil.loop.lockstep import LockstepRun
from quadhil.pio import firmware_elf_path

NEW_PITCH = {"kp": 342.0, "ki": 2.86, "kd": 35.1}


def f32(v):
    return float(np.float32(v))


def sha(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def fly_pitch(tmp_path, name, *flags):
    out = tmp_path / name
    assert main(["step", "pitch", "--no-plot", "--json", "--out", str(out), *flags]) == 0
    return json.loads((out / "step-pitch.json").read_text())


def test_pid_set_save_then_step_flies_the_saved_gains(tmp_path, capsys):
    ee = tmp_path / "ee.bin"
    assert main(["pid", "set", "pitch", *(f"{k}={v}" for k, v in NEW_PITCH.items()), "--save",
                 "--eeprom", str(ee)]) == 0
    saved = fly_pitch(tmp_path, "saved", "--eeprom", str(ee))
    factory = fly_pitch(tmp_path, "factory", "--factory")
    capsys.readouterr()
    assert saved["gains"]["pitch"] == {**{k: f32(v) for k, v in NEW_PITCH.items()},
                                       "i_limit": 60.0, "out_limit": 250.0}
    assert saved["gains_source"] == {"kind": "eeprom", "path": str(ee), "sha256": sha(ee)}
    assert factory["gains"]["pitch"]["kp"] == f32(default_gains()["pitch"]["kp"])
    assert factory["gains_source"]["kind"] == "factory"
    a = np.loadtxt(tmp_path / "saved" / "step-pitch.csv", delimiter=",", skiprows=1, usecols=8)
    b = np.loadtxt(tmp_path / "factory" / "step-pitch.csv", delimiter=",", skiprows=1, usecols=8)
    assert np.max(np.abs(a - b)) > 0.01         # the response changed (pitch_rad differs)


def test_pid_save_and_load_round_trip_every_loop_bit_exactly(tmp_path, capsys):
    a, b, f = tmp_path / "a.bin", tmp_path / "b.bin", tmp_path / "gains.json"
    for i, loop in enumerate(LOOPS):          # a distinct, non-round value in every gain
        values = [f"{k}={default_gains()[loop][k] * (1.0 + 0.0137 * (i + 1) + 0.001 * j):.9g}"
                  for j, k in enumerate(GAIN_KEYS)]
        assert main(["pid", "set", loop, *values, "--save", "--eeprom", str(a)]) == 0
    assert main(["pid", "save", str(f), "--eeprom", str(a)]) == 0
    assert main(["pid", "load", str(f), "--save", "--eeprom", str(b)]) == 0
    capsys.readouterr()
    assert main(["pid", "get", "--json", "--eeprom", str(a)]) == 0
    on_a = json.loads(capsys.readouterr().out)["loops"]
    assert main(["pid", "get", "--json", "--eeprom", str(b)]) == 0
    on_b = json.loads(capsys.readouterr().out)["loops"]
    doc = json.loads(f.read_text())
    assert doc["loops"] == on_a == on_b
    assert on_a != default_gains()
    assert doc["units"]["pitch"]["kp"] == "us/rad" and doc["units"]["pos_x"]["kd"] == "rad/(m/s)"
    assert doc["source"]["target"] == "emu" and doc["version"] == gain_file.VERSION


def test_gains_and_factory_fly_what_they_say(tmp_path, capsys):
    ee, f = tmp_path / "ee.bin", tmp_path / "g.json"
    assert main(["pid", "set", "pitch", "kp=250", "--save", "--eeprom", str(ee)]) == 0
    gains = default_gains()
    gains["pitch"] = {**gains["pitch"], "kp": 150.0, "kd": 12.5}
    gain_file.write(f, gains)
    from_file = fly_pitch(tmp_path, "file", "--eeprom", str(ee), "--gains", str(f))
    factory = fly_pitch(tmp_path, "factory", "--eeprom", str(ee), "--factory")
    capsys.readouterr()
    assert from_file["gains"]["pitch"]["kp"] == 150.0 and from_file["gains"]["pitch"]["kd"] == 12.5
    assert from_file["gains_source"] == {"kind": "file", "path": str(f), "sha256": sha(f)}
    assert factory["gains"]["pitch"]["kp"] == f32(default_gains()["pitch"]["kp"])
    with pytest.raises(SystemExit) as both:             # argparse: exclusive options
        main(["step", "pitch", "--gains", str(f), "--factory", "--out", str(tmp_path)])
    assert both.value.code == 2


def test_a_run_leaves_its_eeprom_image_byte_identical(tmp_path):
    ee = tmp_path / "ee.bin"
    assert main(["pid", "set", "roll", "kp=200", "--save", "--eeprom", str(ee)]) == 0
    before = ee.read_bytes()
    channel = LiveChannel()
    # During the run the board saves different gains to its EEPROM: its copy, not the image.
    channel.submit("set_gains", loop="roll", kp=300.0, ki=20.0, kd=9.0, i_limit=60.0,
                   out_limit=250.0, save=True)
    run = LockstepRun(firmware_elf_path(), scenario.hover(1.0), tmp_path / "h.csv", board=image.from_eeprom(ee),
                      live=channel)
    run.run()
    replies = channel.take_replies()
    assert replies and replies[0]["kind"] == "set_gains" and replies[0]["ok"], replies
    assert ee.read_bytes() == before


@pytest.mark.parametrize("content, needle", [
    ("{not json", "not a JSON gain file"),
    ('{"format": "quadhil-gains", "version": 7, "loops": {}}', "gain file version 7"),
    ('{"roll": {"kp": 1}}', "not a quadhil gain file"),
    ('{"format": "quadhil-gains", "version": 1, "loops": {"wing": {"kp": 1}}}',
     "unknown loop 'wing'"),
    ('{"format": "quadhil-gains", "version": 1, "loops": {"roll": {"kp": 1}}}',
     "roll: missing gain(s) ki, kd, i_limit, out_limit"),
])
def test_bad_gain_files_are_refused_before_the_board(tmp_path, capsys, content, needle):
    f, ee = tmp_path / "bad.json", tmp_path / "ee.bin"
    f.write_text(content)
    assert main(["pid", "load", str(f), "--save", "--eeprom", str(ee)]) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and "\n" not in err
    assert not ee.exists()
    assert main(["sim", "--gains", str(f), "--out", str(tmp_path / "runs")]) == 2
    assert needle in capsys.readouterr().err
    assert not (tmp_path / "runs").exists()


def test_a_gain_file_value_outside_the_firmware_range_names_the_range(tmp_path, capsys):
    gains = default_gains()
    gains["pos_x"]["out_limit"] = 2.0
    doc = gain_file.document(gains)
    f = tmp_path / "g.json"
    f.write_text(json.dumps(doc))
    assert main(["pid", "load", str(f), "--eeprom", str(tmp_path / "ee.bin")]) == 2
    assert "pos_x.out_limit = 2.0 is outside the firmware's range [0, 1.5] rad" in \
        capsys.readouterr().err


def test_the_firmware_accepts_exactly_the_range_protocol_toml_gives(tmp_path):
    """The host checks gains against protocol.toml [gain_range]; the firmware must agree at the
    edges, or the host's check would refuse good gains or let bad ones through."""
    from quadhil.board.client import open_target
    from quadhil.board.msp import ErrorFrame
    with open_target("emu", eeprom=tmp_path / "ee.bin") as c:
        for loop in LOOPS:
            for key, (lo, hi) in gain_file.limits(loop).items():
                g = {**default_gains()[loop], key: hi}
                c.request("QH_SET_GAINS", {"loop": LOOPS.index(loop), **g})
                with pytest.raises(ErrorFrame):
                    c.request("QH_SET_GAINS", {"loop": LOOPS.index(loop),
                                               **{**g, key: hi * 1.001}})


def test_sweep_flies_a_gain_file_and_writes_the_gains_it_flew(tmp_path, capsys):
    gains = default_gains()
    gains["pos_x"] = {**gains["pos_x"], "kp": 0.21, "kd": 0.12}
    f = tmp_path / "g.json"
    gain_file.write(f, gains)
    out = tmp_path / "sweep"
    assert main(["sweep", "kx=1,1.5", "--axis", "x", "--window", "2", "--jobs", "1", "--quiet",
                 "--no-plot", "--gains", str(f), "--out", str(out)]) == 0
    flown = gain_file.read(out / "gains.json")
    assert flown == {n: {k: f32(v) for k, v in g.items()} for n, g in gains.items()}
    assert json.loads((out / "kx-1.json").read_text())["gains_source"]["kind"] == "file"


def test_a_board_on_its_defaults_is_warned_about_and_a_saved_one_is_not(tmp_path, capsys):
    ee = tmp_path / "ee.bin"
    assert main(["pid", "get", "--eeprom", str(ee)]) == 0
    err = capsys.readouterr().err
    assert err.count("warning") == 1 and "its EEPROM is erased" in err
    assert main(["pid", "set", "roll", "kp=180", "--save", "--eeprom", str(ee)]) == 0
    capsys.readouterr()
    assert main(["pid", "get", "--eeprom", str(ee)]) == 0
    assert "warning" not in capsys.readouterr().err
    ee.write_bytes(ee.read_bytes()[:1] + b"\x00" * 4095)  # our layout, but a wrong checksum
    assert main(["config", "get", "--eeprom", str(ee)]) == 0
    assert "failed its checksum" in capsys.readouterr().err
