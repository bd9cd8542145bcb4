"""The sweep/tune/report subcommands: registration into quadhil's parser, help texts, output,
and clear errors with quadhil's exit codes."""

import argparse

import pytest

import fakeloop
from quadhil.cli import experiments as ce
from quadhil.cli import main as cli_main


def test_register_adds_the_subcommands():
    p = argparse.ArgumentParser(prog="quadhil")
    sub = p.add_subparsers(dest="command", required=True)
    ce.register(sub)
    assert set(sub.choices) == {"sweep", "tune", "report"}
    args = p.parse_args(["sweep", "kx=1,2", "--axis", "x", "--jobs", "2"])
    assert args.command == "sweep" and args.spec == "kx=1,2" and args.jobs == 2
    assert args.func is ce.cmd_sweep
    args = p.parse_args(["tune", "--axis", "pitch", "--save"])
    assert args.target == "emu" and args.budget == 40 and args.save
    assert args.func is ce.cmd_tune
    args = p.parse_args(["report", "runs/a", "b.csv", "--out", "r.html", "--html"])
    assert args.inputs == ["runs/a", "b.csv"] and args.html and args.out == "r.html"
    assert args.func is ce.cmd_report


def test_plugs_into_quadhil_cli():
    """quadhil's parser dispatches the subcommands to this module's handlers."""
    from quadhil import cli
    args = cli.build_parser().parse_args(["sweep", "kx=1,2"])
    assert args.func is ce.cmd_sweep


@pytest.mark.parametrize("cmd, words", [
    ("sweep", ["NAME=V1,V2", "--reference", "--jobs", "--dask", "Table 5", "default value"]),
    ("tune", ["--target", "--save", "--budget", "--method", "nelder-mead", "EEPROM"]),
    ("report", ["RUN_DIR_OR_CSV", "--html", "sidecars"]),
])
def test_help_texts(cmd, words, capsys):
    with pytest.raises(SystemExit) as e:
        cli_main([cmd, "--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    for w in words:
        assert w in out, w


def test_cli_sweep_prints_and_saves(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(ce, "RUNNER", fakeloop.fake_runner)
    out_dir = tmp_path / "sw"
    assert cli_main(["sweep", "kx=0.65,1.25,2", "--window", "2", "--out", str(out_dir),
                    "-j", "1", "-q"]) == 0
    out = capsys.readouterr().out
    assert "No --reference given" in out and "default kx = 1.25" in out
    assert "HIL Sim #1" in out and "* lowest RMSE" in out and "runs/min" in out
    assert (out_dir / "sweep.md").exists() and (out_dir / "sweep.csv").exists()
    assert (out_dir / "overlay.png").exists()


@pytest.mark.parametrize("argv, match, code", [
    (["kq=1,2"], "unknown plant parameter 'kq'; valid names: kx, ky, kz, cx, cy, cz, ixx, "
                 "iyy, izz, mass", 2),
    (["kx=1,abc"], "sweep kx: item 2 of 2, 'abc', is not a number", 2),
    (["kx=1,2", "--param", "cy"], "--param: expected NAME=NUMBER, got 'cy'", 2),
    (["kx=1,2", "--ref-column", "x"], "--ref-column needs --reference", 2),
    (["kx=1,2", "--reference", "/nonexistent.csv"], "--reference:", 2),
    (["kx=1,2", "--window", "-1"], "--window must be > 0", 2),
    (["kx=1,2", "--drop", "1.5"], "--drop must be in [0, 1)", 2),
    (["kx=1,2", "--jobs", "2", "--dask", "tcp://127.0.0.1:1"], "exclude each other", 2),
])
def test_cli_sweep_errors(argv, match, code, capsys, monkeypatch, tmp_path):
    monkeypatch.setattr(ce, "RUNNER", fakeloop.fake_runner)
    assert cli_main(["sweep", *argv, "--out", str(tmp_path / "o")]) == code
    assert match in capsys.readouterr().err


def test_cli_jobs_must_be_positive(capsys):
    assert cli_main(["sweep", "kx=1,2", "--jobs", "0"]) == 2
    assert "--jobs must be >= 1, got 0" in capsys.readouterr().err


def test_cli_sweep_failed_run_exit_code(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(ce, "RUNNER", fakeloop.broken_runner)
    assert cli_main(["sweep", "kx=1,5", "--window", "1", "--out", str(tmp_path), "-j", "1",
                    "-q"]) == 1
    assert "FAILED kx=5: RuntimeError: the firmware refused to arm" in capsys.readouterr().out


def test_cli_unreachable_dask_is_a_target_error(capsys, monkeypatch, tmp_path):
    monkeypatch.setattr(ce, "RUNNER", fakeloop.fake_runner)
    from quadhil import experiments as ex
    orig = ex.DaskExecutor.__init__
    monkeypatch.setattr(ex.DaskExecutor, "__init__",
                        lambda self, address, timeout=10.0: orig(self, address, timeout=1.0))
    assert cli_main(["sweep", "kx=1,2", "--dask", "tcp://127.0.0.1:9", "--out",
                    str(tmp_path)]) == 3
    assert "cannot connect to the Dask scheduler at tcp://127.0.0.1:9" in \
        capsys.readouterr().err


def test_errors_are_quadhil_cli_errors():
    from quadhil import cli
    assert (ce.EXIT_FAIL, ce.EXIT_USAGE, ce.EXIT_TARGET) == \
        (cli.EXIT_FAIL, cli.EXIT_USAGE, cli.EXIT_TARGET)
    e = ce.CliError("bad", ce.EXIT_TARGET)
    assert isinstance(e, cli.CliError) and e.code == 3


@pytest.mark.parametrize("argv", [["sweep", "kx=1,2"], ["tune", "--axis", "x", "--no-write",
                                                        "--budget", "2"]])
def test_cli_sweep_and_tune_take_the_load_cell_bias(argv, tmp_path, monkeypatch):
    seen = []

    def recording_runner(task, log_path):
        seen.append(task.scenario.disturbances)
        return fakeloop.fake_runner(task, log_path)
    monkeypatch.setattr(ce, "RUNNER", recording_runner)
    assert cli_main([*argv, "--lc-bias", "0.5,0,0,0,0,0.1", "--gust", "0.2", "--window", "1",
                     "-j", "1", "-q", "--out", str(tmp_path)]) == 0
    assert seen and all(d.loadcell_bias == (0.5, 0, 0, 0, 0, 0.1) and d.gust_std == 0.2
                        for d in seen)
