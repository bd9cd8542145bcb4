"""Only the errors raised on purpose exit 2: an InputError (what the user gave is wrong) or a
CliError is one line; any other exception, a ValueError from a bug included, says it is a bug
and keeps its traceback."""

import pytest

from quadhil.cli import analysis, main
from quadhil.errors import InputError


def raising(error):
    def cmd(args):
        raise error
    return cmd


def a_log(tmp_path):
    log = tmp_path / "run.csv"
    log.write_text("t_s,x_m\n0,0\n")
    return str(log)


def test_an_input_error_is_one_line_and_exit_2(monkeypatch, capsys, tmp_path):
    monkeypatch.setattr(analysis, "cmd_plot", raising(InputError("run.csv: line 3: bad cell")))
    assert main(["plot", a_log(tmp_path)]) == 2
    assert capsys.readouterr().err == "quadhil: error: run.csv: line 3: bad cell\n"


def test_a_plain_value_error_is_reported_as_a_bug_with_its_traceback(monkeypatch, capsys,
                                                                     tmp_path):
    monkeypatch.setattr(analysis, "cmd_plot", raising(ValueError("math domain error")))
    with pytest.raises(ValueError, match="math domain error"):
        main(["plot", a_log(tmp_path)])
    err = capsys.readouterr().err
    assert "quadhil: internal error: ValueError: math domain error" in err
    assert "This is a bug in quadhil, not in what you gave it" in err
