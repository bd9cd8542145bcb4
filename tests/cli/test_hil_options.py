"""`quadhil hil`'s options: it asks before it arms (on a terminal it arms only on y/yes; without
a terminal only --yes arms; --yes never asks), and --duration sets how long it flies."""

import argparse
import io

import pytest

from quadhil import axes
from quadhil.cli import hil
from quadhil.cli.errors import EXIT_FAIL, EXIT_USAGE, CliError
from quadhil.scenario import TAIL_S


class Stdin(io.StringIO):
    def __init__(self, text, tty):
        super().__init__(text)
        self.tty = tty

    def isatty(self):
        return self.tty


def confirm(monkeypatch, yes, text="", tty=True):
    monkeypatch.setattr("sys.stdin", Stdin(text, tty))
    hil.confirmation(argparse.Namespace(yes=yes))("/dev/ttyACM0")


@pytest.mark.parametrize("answer", ["y\n", "yes\n", " Y \n"])
def test_a_terminal_that_says_yes_arms(monkeypatch, capsys, answer):
    confirm(monkeypatch, False, answer)
    assert "arm the motors on /dev/ttyACM0?" in capsys.readouterr().out


@pytest.mark.parametrize("answer", ["\n", "n\n", "no\n", "arm\n", ""])   # "": end of input
def test_anything_else_on_a_terminal_refuses(monkeypatch, answer):
    with pytest.raises(CliError, match="not armed") as e:
        confirm(monkeypatch, False, answer)
    assert e.value.code == EXIT_FAIL


def test_without_a_terminal_only_yes_arms(monkeypatch):
    with pytest.raises(CliError, match="--yes") as e:
        confirm(monkeypatch, False, "y\n", tty=False)
    assert e.value.code == EXIT_USAGE
    confirm(monkeypatch, True, "", tty=False)


def test_yes_never_reads_the_terminal(monkeypatch):
    confirm(monkeypatch, True, "", tty=True)        # an empty stdin would refuse if read


def scenario(*argv):
    from quadhil.cli import build_parser
    return hil.scenario_of(build_parser().parse_args(["hil", "--target", "/dev/ttyACM0",
                                                      "--loadcell", "udp://127.0.0.1:0", *argv]))


def test_duration_is_the_time_flown_after_arming():
    assert scenario("--duration", "7.5").duration == 7.5                      # a hover
    s = scenario("--axis", "pitch", "--duration", "4")
    assert s.duration == 4 and s.step_axis == "pitch" and s.schedule[1][0] == 1.0
    # without it: the step's lead, the paper's window and the tail every step run flies
    assert scenario("--axis", "pitch").duration == 1.0 + axes.AXES["pitch"].window_s + TAIL_S


@pytest.mark.parametrize("argv, needle", [
    (["--duration", "3", "--window", "2"], "give one"),
    (["--axis", "pitch", "--duration", "1"], "exceed the step's 1 s lead"),
])
def test_a_duration_that_cannot_be_flown_is_refused(argv, needle):
    with pytest.raises(CliError, match=needle) as e:
        scenario(*argv)
    assert e.value.code == EXIT_USAGE
