"""`quadhil view`, its console, and the options other commands use to attach the view."""

import argparse
import csv
import io
import math

import pytest

from quadhil.cli import options
from quadhil.cli import view as cli_view
from quadhil.cli.errors import CliError
from quadhil.loop.live import LiveChannel
from quadhil.view import commands

GAINS = {"pitch": {"kp": 190.0, "ki": 20.0, "kd": 9.0, "i_limit": 60.0, "out_limit": 250.0}}


def parser():
    p = argparse.ArgumentParser(prog="quadhil")
    sub = p.add_subparsers(dest="command", required=True)
    cli_view.register(sub)
    s = sub.add_parser("sim")
    options.add_view_options(s)
    return p


@pytest.mark.parametrize("line, kind, args", [
    ("arm", "arm", {}),
    ("save", "save_gains", {}),
    ("step pitch", "setpoint", {"mode": "attitude", "x": 0.0, "y": 0.0, "z": 0.0, "roll": 0.0,
                                "pitch": math.radians(15), "yaw": 0.0}),
    ("step z 0.5", "setpoint", {"mode": "position", "x": 0.0, "y": 0.0, "z": -0.5, "roll": 0.0,
                                "pitch": 0.0, "yaw": 0.0}),
    ("step hold", "setpoint", {"mode": "position", "x": 0.0, "y": 0.0, "z": 0.0, "roll": 0.0,
                               "pitch": 0.0, "yaw": 0.0}),
    ("setpoint mode=attitude yaw=30 z=-1", "setpoint",
     {"mode": "attitude", "yaw": math.radians(30), "z": -1.0}),
    ("gains", "get_gains", {}),
    ("gains pitch kp=200 save", "set_gains",
     {"loop": "pitch", "kp": 200.0, "ki": 20.0, "kd": 9.0, "i_limit": 60.0, "out_limit": 250.0,
      "save": True}),
    ("record", "record_start", {}),
    ("record runs/mine.csv", "record_start", {"path": "runs/mine.csv"}),
    ("record stop", "record_stop", {}),
])
def test_console_lines_are_the_page_commands(line, kind, args):
    k, a = cli_view.parse_console(line, GAINS)
    assert k == kind
    assert commands.check(k, a) == pytest.approx(args)


@pytest.mark.parametrize("line", ["fly", "step up", "gains yaw kp=1", "record a b", "arm now"])
def test_console_rejects_what_it_cannot_read(line):
    with pytest.raises(ValueError):
        cli_view.parse_console(line, GAINS)


def test_view_options_on_another_command_are_prefixed_and_off_by_default():
    args = parser().parse_args(["sim"])
    assert options.live_channel(args) is None
    assert options.attach_view(args, None) is None
    args = parser().parse_args(["sim", "--view", "--view-port", "0", "--no-browser"])
    view = options.attach_view(args, options.live_channel(args))
    try:
        assert view.url.startswith("http://127.0.0.1:")
    finally:
        view.close()


def test_remote_bind_without_token_is_a_usage_error():
    args = parser().parse_args(["view", "--view-bind", "0.0.0.0", "--no-browser"])
    with pytest.raises(CliError, match="token"):
        options.attach_view(args, LiveChannel())


def test_quadhil_view_flies_serves_and_takes_console_commands(elf, tmp_path, monkeypatch,
                                                            capsys):
    monkeypatch.setattr("sys.stdin", io.StringIO(f"record {tmp_path / 'rec.csv'}\n"))
    args = parser().parse_args(["view", "--duration", "1.5", "--no-browser",
                                "--out", str(tmp_path)])
    assert args.func(args) == 0
    out = capsys.readouterr().out
    assert "live view: http://127.0.0.1:" in out
    assert f"record_start #1: ok path={tmp_path / 'rec.csv'}" in out
    with open(tmp_path / "rec.csv", newline="") as f:
        assert len(list(csv.reader(f))) > 100          # 1.5 s at 125 Hz, from the first step
    assert (tmp_path / "view-hover.csv").exists()


def test_the_readme_pitch_view_holds_its_step_on_the_stand(elf, tmp_path, monkeypatch):
    """`quadhil view --axis pitch` flies the step on the single-axis stand and then holds it; a
    free body tilted in attitude mode would have run out of the HIL frame's range at ~17 s."""
    monkeypatch.setattr("sys.stdin", io.StringIO(""))
    args = parser().parse_args(["view", "--axis", "pitch", "--duration", "30", "--speed", "50",
                                "--no-browser", "--out", str(tmp_path)])
    assert args.func(args) == 0
    with open(tmp_path / "view-step-pitch.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert float(rows[-1]["t_s"]) >= 29.9
    assert max(abs(float(r[c])) for r in rows for c in ("x_m", "y_m", "z_m")) <= 0.06
    assert float(rows[-1]["pitch_rad"]) == pytest.approx(math.radians(15), abs=math.radians(1))
