"""One language across commands: the disturbance options checked by one validator (the same bad
value, the same exit-2 message on sim, sweep and tune), the live view's options named alike, and
the exit codes of every board-facing command: 2 for bad input, 3 for an unreachable target."""

import pytest

from quadhil import protocol
from quadhil.cli import build_parser, main
from quadhil.cli import experiments as ce

NO_BOARD = "/dev/ttyNOPE"


def no_run(task, log_path):
    raise AssertionError("the options should have been refused before any run")


@pytest.fixture
def commands(tmp_path, monkeypatch):
    """sim, sweep and tune, each with whatever it needs besides the option under test."""
    monkeypatch.setattr(ce, "RUNNER", no_run)
    out = ["--out", str(tmp_path / "out")]
    return {"sim": ["sim", *out],
            "sweep": ["sweep", "kx=1,2", "-j", "1", "-q", *out],
            "tune": ["tune", "--axis", "pitch", "--no-write", "-j", "1", "-q", *out]}


def assert_same_usage_error(commands, argv, needle, capsys):
    """Every command exits 2 with the one same error line, which names the problem."""
    lines = {}
    for name, base in commands.items():
        assert main([*base, *argv]) == 2, name
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1, err
        lines[name] = err[0]
    assert needle in lines["sim"]
    assert lines["sweep"] == lines["sim"] and lines["tune"] == lines["sim"]


@pytest.mark.parametrize("option, value, needle", [
    ("--gust", "-1", "--gust must be in [0, 100] N"),
    ("--gust", "nan", "--gust must be in [0, 100] N"),
    ("--lc-noise", "-0.1", "--lc-noise must be in [0, 100] N or N m"),
    ("--latency", "-0.01", "--latency must be in [0, 1] s"),
    ("--latency", "1e9", "--latency must be in [0, 1] s"),
    ("--jitter", str(protocol.load().step_period_s),
     f"--jitter must be in [0, {protocol.load().step_period_s:g}) s"),
    ("--drop", "1.5", "--drop must be in [0, 1)"),
    ("--wind", "1,2", "--wind: expected 3 comma-separated numbers"),
    ("--wind", "1,inf,0", "--wind: numbers must be finite"),
    ("--lc-bias", "1,2,3", "--lc-bias: expected 6 comma-separated numbers"),
])
def test_a_bad_disturbance_is_the_same_usage_error_everywhere(commands, option, value, needle,
                                                              capsys):
    assert_same_usage_error(commands, [option, value], needle, capsys)


@pytest.mark.parametrize("argv, needle", [
    (["--size", "0"], "--size must be a non-zero number"),
    (["--window", "-1"], "--window must be > 0"),
    (["--param", "kx=-1"], "drag coefficient kx must be >= 0"),
    (["--param", "kq=1"], "unknown plant parameter 'kq'"),
    (["--elf", "/nonexistent.elf"], "/nonexistent.elf not found"),
])
def test_step_and_plant_options_are_checked_alike(commands, argv, needle, capsys):
    assert_same_usage_error(commands, argv, needle, capsys)


def test_the_disturbance_options_are_declared_alike_on_sim_sweep_and_tune():
    p = build_parser()
    dist = ["--wind", "1,0,0", "--gust", "0.2", "--lc-noise", "0.1", "--lc-bias", "0,0,0.5,0,0,0",
            "--latency", "0.01", "--jitter", "0.001", "--drop", "0.1", "--seed", "3"]
    keys = ("wind", "gust", "lc_noise", "lc_bias", "latency", "jitter", "drop", "seed")
    parsed = [vars(p.parse_args(argv + dist)) for argv in
              (["sim"], ["sweep", "kx=1"], ["tune", "--axis", "x"])]
    for args in parsed[1:]:
        assert {k: args[k] for k in keys} == {k: parsed[0][k] for k in keys}


@pytest.mark.parametrize("argv", [["view"], ["sim", "--view"],
                                  ["hil", "--target", NO_BOARD, "--loadcell", "udp://:0",
                                   "--view"]])
def test_the_live_view_options_are_named_alike(argv):
    args = build_parser().parse_args([*argv, "--view-bind", "0.0.0.0", "--view-port", "8123",
                                      "--view-token", "s3cret", "--view-rate", "40",
                                      "--no-browser"])
    assert (args.view, args.view_bind, args.view_port, args.view_token, args.view_rate,
            args.no_browser) == (True, "0.0.0.0", 8123, "s3cret", 40.0, True)


# --- exit codes of the commands that talk to a board ------------------------------------------

@pytest.fixture
def files(tmp_path):
    (tmp_path / "gains.json").write_text('{"pitch": {"kp": 1}}')
    (tmp_path / "cal.csv").write_text("1,2\n")
    return tmp_path


@pytest.mark.parametrize("argv, needle", [
    (["pid", "set", "roll"], "give a loop and NAME=VALUE pairs"),
    (["pid", "set", "roll", "kq=1"], "unknown gain"),
    (["pid", "get", "roll"], "takes no loop"),
    (["pid", "load"], "give one gain FILE"),
    (["pid", "save"], "give one gain FILE"),
    (["pid", "load", "{d}/missing.json"], "cannot read"),
    (["pid", "load", "{d}/gains.json"], "not a quadhil gain file"),
    (["pid", "get", "--save"], "--save applies to set and load"),
    (["pid", "get", "--timeout", "0"], "--timeout must be in (0, 60] s"),
    (["config", "set"], "give NAME=VALUE pairs"),
    (["config", "set", "source=bogus"], "must be one of"),
    (["traj", "upload"], "give the waypoint CSV"),
    (["traj", "upload", "{d}/missing.csv"], "cannot read"),
    (["traj", "status", "{d}/x.csv"], "takes no file"),
    (["tune", "--axis", "pitch", "--loop", "wing"], "unknown loop"),
    (["hil", "--target", "emu", "--loadcell", "udp://127.0.0.1:0"], "quadhil emu --pty-link"),
    (["hil", "--target", NO_BOARD, "--loadcell", "replay:{d}/missing.csv"], "missing.csv"),
    (["hil", "--target", NO_BOARD, "--loadcell", "udp://127.0.0.1:0", "--calibration",
      "{d}/cal.csv"], "6x6"),
    (["hil", "--target", NO_BOARD, "--loadcell", "udp://127.0.0.1:0", "--axis", "pitch",
      "--size", "0"], "--size must be a non-zero number"),
    (["flash", "--target", "emu"], "must be a serial device"),
    (["flash", "--target", "socket://127.0.0.1:9"], "must be a serial device"),
])
def test_bad_input_to_a_board_command_exits_2(argv, needle, files, capsys):
    assert main([a.format(d=files) for a in argv]) == 2
    assert needle in capsys.readouterr().err


@pytest.mark.parametrize("argv", [
    ["pid", "get", "--target", NO_BOARD],
    ["pid", "set", "roll", "kp=1", "--target", "socket://127.0.0.1:9"],
    ["config", "get", "--target", NO_BOARD],
    ["traj", "status", "--target", "socket://127.0.0.1:9"],
    ["tune", "--axis", "pitch", "--target", NO_BOARD],
    ["hil", "--target", NO_BOARD, "--loadcell", "udp://127.0.0.1:0"],
    ["flash", "--target", NO_BOARD],
])
def test_an_unreachable_target_exits_3(argv, capsys, monkeypatch):
    monkeypatch.setattr(ce, "RUNNER", no_run)
    assert main(argv) == 3
    assert argv[argv.index("--target") + 1].split("//")[-1] in capsys.readouterr().err
