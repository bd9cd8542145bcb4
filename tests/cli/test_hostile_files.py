"""Files are checked before they are read: a FIFO or a device is refused without blocking or
reading for ever, a huge file by its size, deep nesting and numbers no float holds by name;
gain files' version and units are read and checked; empty or partial baselines are refused.
Each is one line and exit 2, never a traceback."""

import json
import os
import subprocess
import sys

import pytest

from quadhil.board import gain_file
from quadhil.board.gains import default_gains
from quadhil.cli import main
from quadhil.experiments import baseline as bl


def gains_doc(**changes):
    doc = gain_file.document(default_gains())
    doc.update(changes)
    return doc


def one_line(capsys, says):
    err = capsys.readouterr().err
    assert says in err and err.count("\n") == 1 and "Traceback" not in err, err


def cli(*args, timeout=60):
    """The CLI in a subprocess: on a file that blocks, the test ends instead of hanging."""
    return subprocess.run([sys.executable, "-m", "quadhil.cli", *args], capture_output=True,
                          text=True, timeout=timeout)


def test_a_fifo_is_refused_at_once(tmp_path):
    fifo = tmp_path / "gains.json"
    os.mkfifo(fifo)
    r = cli("pid", "load", str(fifo), "--eeprom", str(tmp_path / "ee.bin"), timeout=30)
    assert r.returncode == 2 and f"{fifo}: is a FIFO, not a regular file" in r.stderr


def test_dev_zero_is_refused_at_once(tmp_path):
    r = cli("pid", "load", "/dev/zero", "--eeprom", str(tmp_path / "ee.bin"), timeout=30)
    assert r.returncode == 2 and "/dev/zero: is a character device" in r.stderr


def test_a_huge_file_is_refused_by_its_size(tmp_path, capsys):
    big = tmp_path / "gains.json"
    with open(big, "wb") as f:
        f.truncate(64 << 20)        # sparse: 64 MB that take no disk
    assert main(["pid", "load", str(big), "--eeprom", str(tmp_path / "ee.bin")]) == 2
    one_line(capsys, "larger than 16777216 bytes")


def test_deep_nesting_is_refused(tmp_path, capsys):
    deep = tmp_path / "gains.json"
    deep.write_text("[" * 100_000 + "]" * 100_000)
    assert main(["pid", "load", str(deep), "--eeprom", str(tmp_path / "ee.bin")]) == 2
    one_line(capsys, "nested deeper than 32 levels")


def test_a_400_digit_gain_is_out_of_range(tmp_path, capsys):
    doc = gains_doc()
    doc["loops"]["pitch"]["kp"] = 10 ** 400
    f = tmp_path / "gains.json"
    f.write_text(json.dumps(doc))
    assert main(["pid", "load", str(f), "--eeprom", str(tmp_path / "ee.bin")]) == 2
    one_line(capsys, "pitch.kp = 10000000000000000000... is outside the firmware's range")


@pytest.mark.parametrize("change, says", [
    ({"version": True}, "gain file version True"),
    ({"version": 1.0}, "gain file version 1.0"),
    ({"units": {"pitch": {"kp": "deg", "ki": "x", "kd": "x", "i_limit": "x", "out_limit": "x"}}},
     "pitch: units"),
    ({"units": "us"}, "\"units\" must be an object"),
])
def test_gain_file_version_and_units_are_checked(tmp_path, capsys, change, says):
    f = tmp_path / "gains.json"
    f.write_text(json.dumps(gains_doc(**change)))
    assert main(["pid", "load", str(f), "--eeprom", str(tmp_path / "ee.bin")]) == 2
    one_line(capsys, says)


def baseline_doc(metrics):
    return {"format": bl.FORMAT, "version": bl.VERSION, "protocol_sha256": bl.protocol_sha256(),
            "scenarios": {"hover": {"metrics": metrics}}}


FULL = {m: {"value": 0.1, "tolerance": 1} for m in bl.HOVER_METRICS}


@pytest.mark.parametrize("metrics, says", [
    ({}, "hover: incomplete, no max_dev_m, final_dev_m"),
    ({"max_dev_m": FULL["max_dev_m"]}, "hover: incomplete, no final_dev_m"),
    ({**FULL, "max_dev_m": {"value": 10 ** 400, "tolerance": 1}}, "hover.max_dev_m: expected"),
])
def test_an_empty_partial_or_overflowing_baseline_is_refused(tmp_path, capsys, metrics, says):
    f = tmp_path / "baseline.json"
    f.write_text(json.dumps(baseline_doc(metrics)))
    assert main(["check", str(f), "--eeprom", str(tmp_path / "none.bin")]) == 2
    one_line(capsys, says)


def test_a_run_never_writes_over_its_own_reference(tmp_path, capsys):
    d = tmp_path / "D"
    assert main(["step", "pitch", "--no-plot", "--factory", "--out", str(d)]) == 0
    ref = d / "step-pitch.csv"
    measured = ref.read_bytes()
    capsys.readouterr()
    assert main(["step", "pitch", "--no-plot", "--factory", "--reference", str(ref),
                 "--out", str(d)]) == 2
    one_line(capsys, f"--reference {ref} is also what this command writes")
    assert ref.read_bytes() == measured


@pytest.mark.parametrize("command", [["step", "pitch", "--no-plot", "--factory"],
                                     ["emu", "--duration", "0.1"],
                                     ["flash", "--port", "/dev/null"]])
def test_every_command_names_a_truncated_elf(tmp_path, capsys, command):
    from quadhil.pio import firmware_elf_path
    cut = tmp_path / "cut.elf"
    cut.write_bytes(firmware_elf_path().read_bytes()[:20000])
    assert main([*command, "--elf", str(cut), *(["--out", str(tmp_path)]
                                                  if command[0] == "step" else [])]) == 2
    one_line(capsys, f"--elf: {cut} is truncated: 20000 bytes")


BOM = b"\xef\xbb\xbf"


def test_a_headerless_waypoint_csv_keeps_its_first_row(tmp_path):
    from quadhil import scenario
    from quadhil.cli.board import read_waypoints
    traj = tmp_path / "traj.csv"
    traj.write_bytes(BOM + b"0.5,0,0,-1,0\n2,1,0,-1,0\n")      # as a spreadsheet saves it
    assert [p.t for p in read_waypoints(str(traj))] == [0.5, 2.0]
    wp = tmp_path / "wp.csv"
    wp.write_bytes(BOM + b"0,position,0,0,-1,0,0,0\n2,position,1,0,-1,0,0,0\n")
    assert scenario.from_csv(str(wp)).schedule[0][1].z == -1.0


def test_a_first_row_with_a_typo_is_refused_not_skipped(tmp_path, capsys):
    traj = tmp_path / "traj.csv"
    traj.write_text("0.5x,0,0,-1,0\n2,1,0,-1,0\n")
    assert main(["traj", "upload", str(traj), "--eeprom", str(tmp_path / "ee.bin")]) == 2
    one_line(capsys, "line 1: expected t_s,x_m,y_m,z_m,yaw_deg[,interp], got 0.5x")


def test_compare_refuses_traces_whose_metrics_overflow(tmp_path, capsys):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    a.write_text("t_s,pitch_rad\n0,0\n0.1,1e308\n0.2,-1e308\n0.3,1e308\n")
    b.write_text("t_s,pitch_rad\n0,0\n0.1,0.1\n0.2,0.1\n0.3,0.1\n")
    assert main(["compare", str(a), str(b), "--axis", "pitch"]) == 2
    one_line(capsys, "compare: rmse inf and r nan: the traces' values overflow a double")


def limited(size):
    """A subprocess whose files may not grow past `size` bytes: writes fail as on a full disk."""
    import resource
    import signal

    def apply():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (size, size))
    return apply


def test_a_full_disk_is_one_line_a_failed_record_and_no_temporaries(tmp_path):
    out = tmp_path / "run"
    r = subprocess.run([sys.executable, "-m", "quadhil.cli", "step", "pitch", "--no-plot",
                        "--factory", "--out", str(out)], capture_output=True, text=True,
                       timeout=120, preexec_fn=limited(60_000))
    assert r.returncode == 1 and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    assert f"cannot write {out / 'step-pitch.csv'}: File too large" in r.stderr
    record = json.loads((out / "step-pitch.json").read_text())
    assert record["status"] == "failed" and "cannot write" in record["reason"]
    lines = (out / "step-pitch.csv").read_text().splitlines()
    width = len(lines[0].split(","))
    assert all(len(line.split(",")) == width for line in lines)     # whole rows only
    assert sorted(p.name for p in out.iterdir()) == ["step-pitch.csv", "step-pitch.json"]


def test_pid_save_on_a_full_disk_leaves_the_old_file_and_no_temporary(tmp_path):
    f = tmp_path / "gains.json"
    f.write_text("old")
    ee = tmp_path / "ee.bin"
    assert main(["pid", "set", "roll", "kp=150", "--save", "--eeprom", str(ee)]) == 0
    r = subprocess.run([sys.executable, "-m", "quadhil.cli", "pid", "save", str(f),
                        "--eeprom", str(ee)], capture_output=True, text=True, timeout=60,
                       preexec_fn=limited(1000))
    assert r.returncode == 1 and r.stderr.count("\n") == 1, r.stderr
    assert f"cannot write {f}: File too large" in r.stderr
    assert f.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ee.bin", "ee.bin.lock", "gains.json"]
