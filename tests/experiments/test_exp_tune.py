"""Gain tuning: improves a detuned start within a small budget, respects the budget and the
bounds, equal serially and in parallel, and writes, verifies and saves the result on a target."""

import io
import json

import pytest

import fakeboard
import fakeloop
from quadhil.analysis.metrics import step_metrics, step_traces
from quadhil.board.gains import read_gains
from quadhil.cli import experiments as ce
from quadhil.cli import main as cli_main
from quadhil.cli.options import open_target
from quadhil import experiments as ex

PITCH = ex.default_gains()["pitch"]
DETUNED = {"kp": PITCH["kp"] / 3, "kd": PITCH["kd"] * 3}


def tune(tmp_path, name="t", **kw):
    kw.setdefault("runner", fakeloop.fake_runner)
    kw.setdefault("executor", ex.SerialExecutor())
    kw.setdefault("progress", False)
    kw.setdefault("report", lambda line: None)
    kw.setdefault("window", 2.0)
    return ex.tune_gains("pitch", out_dir=tmp_path / name, **kw)


@pytest.mark.parametrize("method", ["nelder-mead", "de"])
def test_tune_improves_a_detuned_start(tmp_path, method):
    lines = []
    res = tune(tmp_path, start=DETUNED, budget=20, method=method, report=lines.append)
    assert res.loops == ("pitch",) and res.evaluations <= 20
    history = res.stages[0].history
    assert history[0]["pitch.kp"] == pytest.approx(DETUNED["kp"], rel=1e-6)    # the start is run 1
    assert res.start_cost == history[0]["cost"]
    assert res.best_cost < 0.7 * res.start_cost
    best = res.best["pitch"]
    assert best["i_limit"] == 60.0 and best["out_limit"] == 250.0   # not tuned
    for name, (lo, hi) in res.stages[0].bounds.items():
        assert lo <= best[name.partition(".")[2]] <= hi
    assert any(line.startswith("iter") and "best cost" in line and "kp=" in line
               for line in lines)
    saved = json.loads((tmp_path / "t" / "tune.json").read_text())
    assert saved["best_cost"] == res.best_cost and saved["kind"] == "tune"
    assert (tmp_path / "t" / "history.csv").read_text().count("\n") == res.evaluations + 1
    assert (tmp_path / "t" / "start.csv").exists() and (tmp_path / "t" / "best.csv").exists()
    assert (tmp_path / "t" / "tune.png").exists()


def test_tune_parallel_equals_serial(tmp_path):
    serial = tune(tmp_path, "s", start=DETUNED, budget=12, method="de")
    with ex.PoolExecutor(2) as pool:
        parallel = tune(tmp_path, "p", start=DETUNED, budget=12, method="de", executor=pool)
    strip = lambda h: [{k: v for k, v in r.items() if k != "logs"} for r in h]  # noqa: E731
    assert strip(serial.stages[0].history) == strip(parallel.stages[0].history)
    assert serial.best == parallel.best
    assert (tmp_path / "s" / "best.csv").read_bytes() == (tmp_path / "p" / "best.csv").read_bytes()


def test_tune_input_errors(tmp_path):
    with pytest.raises(ex.ExperimentError, match=r"start pitch.kp = 1 is outside its bounds"):
        tune(tmp_path, start={"kp": 1.0})
    with pytest.raises(ex.ExperimentError, match=r"--bounds kd=2:1: need 0 < low < high"):
        tune(tmp_path, bounds={"kd": (2.0, 1.0)})
    with pytest.raises(ex.ExperimentError, match=r"--bounds i_limit: not a tuned gain"):
        tune(tmp_path, bounds={"i_limit": (0.5, 2.0)})
    with pytest.raises(ex.ExperimentError, match=r"unknown loop 'wing'; loops are roll, pitch"):
        tune(tmp_path, loop="wing")
    with pytest.raises(ex.ExperimentError, match=r"--budget must be >= 2"):
        tune(tmp_path, budget=1)


def test_step_cost_normalization(tmp_path):
    res = tune(tmp_path, budget=2, start=DETUNED)
    log = res.scenarios[0]["start_log"]
    c = ex.step_cost(log, "pitch", "rmse", overshoot_weight=0.0, steady_weight=0.0,
                     oscillation_weight=0.0)
    assert 0 < c["cost"] == c["rmse"] < 1 and 0 < c["itae"] < 1
    # the default objective adds the overshoot, the final error and the end swing, each per
    # step size
    rec, start = step_metrics(log, "pitch"), res.scenarios[0]["start"]
    full = ex.step_cost(log, "pitch")
    _, _, sp = step_traces(log, "pitch")
    size = abs(sp[-1] - sp[0])
    assert full["cost"] == pytest.approx(c["itae"] + rec["overshoot_pct"] / 100
                                         + abs(rec["final_error_rad"]) / size
                                         + rec["oscillation_rad"] / size, rel=1e-9)
    assert start["cost"] == pytest.approx(full["cost"], rel=1e-9)


# --- the CLI: start from the target, write, verify, save -----------------------------------

@pytest.fixture
def board(tmp_path):
    b = fakeboard.FakeBoard(tmp_path / "eeprom.json")
    yield b
    b.close()


def test_cli_tune_writes_verifies_and_saves(tmp_path, board, monkeypatch, capsys):
    monkeypatch.setattr(ce, "RUNNER", fakeloop.fake_runner)
    # The board holds detuned pitch gains: they are the start.
    board.gains["pitch"].update(DETUNED)
    rc = cli_main(["tune", "--axis", "pitch", "--target", board.url, "--budget", "12",
                  "--window", "2", "--jobs", "1", "--out", str(tmp_path / "tune"), "--save",
                  "--quiet", "--yes"])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert "written to socket://" in out and "verified; saved to EEPROM" in out
    assert "pitch was" in out and "pitch now" in out
    res = json.loads((tmp_path / "tune" / "tune.json").read_text())
    assert res["start"]["pitch"]["kp"] == pytest.approx(DETUNED["kp"], rel=1e-6)
    assert res["best_cost"] < res["start_cost"]
    for k in ("kp", "ki", "kd"):
        assert board.gains["pitch"][k] == pytest.approx(res["best"]["pitch"][k], rel=1e-6)
    assert board.log.count("QH_SET_GAINS") == 1 and "EEPROM_WRITE" in board.log
    assert json.loads((tmp_path / "eeprom.json").read_text())["pitch"]["kp"] == \
        pytest.approx(res["best"]["pitch"]["kp"], rel=1e-6)
    # A later session sees the saved gains.
    assert fakeboard.FakeBoard(tmp_path / "eeprom.json").gains["pitch"]["kp"] == \
        pytest.approx(res["best"]["pitch"]["kp"], rel=1e-6)


def test_cli_tune_asks_before_it_writes_to_a_real_board(tmp_path, board, monkeypatch, capsys):
    """Without a terminal and without --yes nothing flies; a "no" on the terminal leaves the
    board as it was, its gains in gains.json."""
    monkeypatch.setattr(ce, "RUNNER", fakeloop.fake_runner)
    board.gains["pitch"].update(DETUNED)
    argv = ["tune", "--axis", "pitch", "--target", board.url, "--budget", "4", "--window", "1",
            "-j", "1", "--quiet"]
    assert cli_main([*argv, "--out", str(tmp_path / "a")]) == 2
    assert "confirm on a terminal, or pass --yes" in capsys.readouterr().err
    assert not (tmp_path / "a").exists() and "QH_SET_GAINS" not in board.log

    class Terminal(io.StringIO):
        def isatty(self):
            return True
    monkeypatch.setattr("sys.stdin", Terminal("n\n"))
    assert cli_main([*argv, "--out", str(tmp_path / "b")]) == 1
    cap = capsys.readouterr()
    assert f"write the tuned gains to {board.url}? [y/N]" in cap.out
    assert "not confirmed" in cap.err and "QH_SET_GAINS" not in board.log
    assert (tmp_path / "b" / "gains.json").exists()


def test_cli_tune_constraints_are_met_or_nothing_is_written(tmp_path, monkeypatch, capsys):
    """The model's pitch loop from the detuned start: an overshoot limit it reaches is met and
    said so; one no gain set reaches (0.001 %) is NOT MET, exit 1, nothing written."""
    monkeypatch.setattr(ce, "RUNNER", fakeloop.fake_runner)
    eeprom = tmp_path / "ee.bin"
    argv = ["tune", "--axis", "pitch", "--start", f"kp={DETUNED['kp']:g},kd={DETUNED['kd']:g}",
            "--budget", "12", "--window", "2", "-j", "1", "--quiet", "--eeprom", str(eeprom)]
    assert cli_main([*argv, "--max-overshoot", "40", "--out", str(tmp_path / "met")]) == 0
    out = capsys.readouterr().out
    line = next(ln for ln in out.splitlines() if ln.startswith("constraint pitch:"))
    assert line.startswith("constraint pitch: overshoot_pct <= 40.00 %: start ") and \
        line.endswith(", met"), line
    assert out.splitlines()[out.splitlines().index(line) + 1].startswith(
        "result: every constraint met")
    res = json.loads((tmp_path / "met" / "tune.json").read_text())
    assert res["constraints"][0]["tuned"] <= 40 and res["constraints"][0]["met"]
    assert "written to emu" in out

    assert cli_main([*argv, "--max-overshoot", "0.001", "--max-final-error", "0.5", "--out",
                     str(tmp_path / "unmet")]) == 1
    out = capsys.readouterr().out
    assert "overshoot_pct <= 0.00 %" in out and ", NOT MET" in out
    assert "|final_error_rad| <= 0.500 deg" in out
    assert "result: NOT MET: the tuned gains break" in out
    assert "not written to emu: the tuned gains break the constraints" in out


def test_cli_tune_no_write_leaves_the_target_alone(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(ce, "RUNNER", fakeloop.fake_runner)
    rc = cli_main(["tune", "--axis", "pitch", "--no-write", "--budget", "4", "--window", "1",
                  "-j", "1", "--out", str(tmp_path / "t"), "--quiet", "--json"])
    assert rc == 0
    res = json.loads(capsys.readouterr().out)
    assert res["written"] is False and res["evaluations"] <= 4


@pytest.mark.parametrize("argv, match, code", [
    (["--tune", "kp,kx"], "--tune: unknown gain", 2),
    (["--start", "kp=abc"], "--start: expected NAME=NUMBER", 2),
    (["--start", "kq=1"], "--start: unknown gain", 2),
    (["--bounds", "kp=1"], "--bounds: expected GAIN=LOW:HIGH", 2),
    (["--loop", "wing"], "--loop: unknown loop 'wing'", 2),
    (["--param", "kq=1"], "unknown plant parameter 'kq'; valid names: kx", 2),
    (["--save", "--no-write"], "exclude each other", 2),
    (["--target", "/dev/nonexistent-tty"], "no such port: /dev/nonexistent-tty", 3),
])
def test_cli_tune_errors(argv, match, code, capsys, monkeypatch):
    monkeypatch.setattr(ce, "RUNNER", fakeloop.fake_runner)
    assert cli_main(["tune", "--axis", "pitch", *argv]) == code
    assert match in capsys.readouterr().err


def test_firmware_tune_on_emu_persists(tmp_path, firmware, capsys):
    """The real loop: a detuned pitch loop tuned on the emulator, written to the emulated
    board, saved to its EEPROM file and read back by a new emulator session."""
    eeprom = tmp_path / "emu-eeprom.bin"
    rc = cli_main(["tune", "--axis", "pitch", "--start", f"kp={0.4 * PITCH['kp']:g},kd={2.2 * PITCH['kd']:g}", "--budget", "8",
                  "--window", "1.5", "--out", str(tmp_path / "t"), "--save", "--quiet",
                  "--eeprom", str(eeprom), "--elf", firmware])
    out = capsys.readouterr().out
    assert rc == 0, out
    res = json.loads((tmp_path / "t" / "tune.json").read_text())
    assert res["best_cost"] < res["start_cost"]
    with open_target("emu", 0.5, firmware, eeprom) as c:
        g = read_gains(c)["pitch"]
    for k in ("kp", "ki", "kd"):
        assert g[k] == pytest.approx(res["best"]["pitch"][k], rel=1e-6)
