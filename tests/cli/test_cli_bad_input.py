"""Every command, every argument, a corpus of bad values: each is refused before any work with
exit 2 and a message naming the argument or the value, never a traceback.

The commands and their arguments come from the parser, so a new one is covered as it is added:
a new command needs its entry in BASES (an invocation that is valid and reaches its work), and
each argument gets the bad values of its kind, which its type declares (quadhil.cli.values);
an argument without one gets the values nothing accepts (empty, not UTF-8, too long) and those
of EXTRA. Work is stubbed out (the emulator stepping, a lockstep run, PlatformIO, the
experiments' runner), so a value that is wrongly accepted shows as the base's outcome."""

import argparse
import contextlib
import io
import json

import pytest

from quadhil import state

from quadhil.cli import build_parser, main
from quadhil.cli import experiments as ce
from quadhil.cli import firmware as cf
from quadhil.cli import options
from quadhil.cli.values import Number, Vector
from quadhil.emulator import Emulator
from quadhil.experiments import baseline as bl
from quadhil.loop.lockstep import LockstepRun
from quadhil.loop.runlog import MOTOR_COLUMNS

NOT_UTF8 = "\udcff\udcfe"           # how undecodable bytes in argv reach Python
TOO_LONG = "9" * 5000
NOTHING_TAKES = ["", NOT_UTF8, TOO_LONG]


class Work(Exception):
    """A command got past its checks."""


def work(*args, **kwargs):
    raise Work


@pytest.fixture
def files(tmp_path):
    d = {"dir": tmp_path / "folder", "bin": tmp_path / "image.png", "log": tmp_path / "log.csv",
         "missing": tmp_path / "missing.csv", "out": tmp_path / "out", "ee": tmp_path / "ee.bin"}
    d["dir"].mkdir()
    d["bin"].write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\xff\xfe\x00")
    d["log"].write_text("t_s,pitch_rad,sp_pitch_rad\n0,0,0\n1,0.1,0.2\n2,0.2,0.2\n")
    d["flight"] = tmp_path / "flight.csv"
    cols = ["t_s", *state.COLUMNS, *MOTOR_COLUMNS]
    d["flight"].write_text(",".join(cols) + "\n" + "".join(
        f"{0.008 * (k + 1):g}," + ",".join(["0"] * 12) + ",1000,1000,1000,1000\n"
        for k in range(60)))
    d["ee8k"] = tmp_path / "ee8k.bin"
    d["ee8k"].write_bytes(b"\xff" * 8192)
    d["baseline"] = tmp_path / "baseline.json"
    d["baseline"].write_text(json.dumps({
        "format": bl.FORMAT, "version": bl.VERSION, "protocol_sha256": bl.protocol_sha256(),
        "scenarios": {"hover": {"metrics": {m: {"value": 0, "tolerance": 1}
                                            for m in bl.HOVER_METRICS}}}}))
    return {k: str(v) for k, v in d.items()}


def bases(f) -> dict:
    """command: (a valid invocation reaching its work, {positional: [templates with {}]})."""
    out = ["--out", f["out"]]
    ee = ["--eeprom", f["ee"]]
    return {
        "build": ([], {}),
        "flash": (["--port", "/dev/null"], {}),
        "sim": (out, {}),
        "profile": (["--out", f["out"] + ".json"], {}),
        "step": (["pitch", *out], {"axis": [["{}", *out]]}),
        "emu": (ee, {}),
        "hil": (["--target", "socket://127.0.0.1:9", "--loadcell", "udp://127.0.0.1:0", *out],
                {}),
        "pid": (["get", *ee], {"action": [["{}", *ee]], "loop": [["set", "{}", "kp=1", *ee],
                                                                  ["load", "{}", *ee]],
                               "values": [["set", "pitch", "{}", *ee]]}),
        "config": (["get", *ee], {"action": [["{}", *ee]], "values": [["set", "{}", *ee]]}),
        "lock": (["status", *ee], {"action": [["{}", *ee]]}),
        "traj": (["status", *ee], {"action": [["{}", *ee]], "file": [["upload", "{}", *ee]]}),
        "plot": ([f["log"], "--out", f["out"] + ".png"], {"log": [["{}"]]}),
        "compare": ([f["log"], f["log"], "--axis", "pitch"],
                    {"a": [["{}", f["log"], "--axis", "pitch"]],
                     "b": [[f["log"], "{}", "--axis", "pitch"]]}),
        # A reference: without, the sweep's first failed run is its reference's (exit 2).
        "sweep": (["kx=1,2", "-j", "1", "-q", "--reference", f["log"], *out],
                  {"spec": [["{}", "-j", "1", "-q", "--reference", f["log"], *out]]}),
        "tune": (["--axis", "pitch", "--no-write", *ee, "-j", "1", "-q", *out], {}),
        "freq": (["--loop", "pitch", *out], {}),
        "report": ([f["log"], "--out", f["out"] + ".md"], {"inputs": [["{}"]]}),
        "view": (["--no-browser", *out], {}),
        "identify": ([f["flight"], "--params", "kx,mass", *out],
                     {"flight": [["{}", "--params", "kx", *out]]}),
        "verify": ([f["log"], "--axis", "pitch", *out],
                   {"measured": [["{}", "--axis", "pitch", *out]]}),
        "baseline": (["--out", f["out"] + ".json", "-j", "1", *ee],
                     {"scenarios": [["{}", "--out", f["out"] + ".json", "-j", "1", *ee]]}),
        "check": ([f["baseline"], "-j", "1", *ee], {"baseline": [["{}", "-j", "1", *ee]]}),
    }


def kind_values(kind, f) -> list[str]:
    """The bad values of each kind of argument besides NOTHING_TAKES."""
    under_a_file = f["bin"] + "/sub"
    long_name = f["dir"] + "/" + "x" * 300
    files_in = [f["dir"], f["missing"], under_a_file, long_name]
    return {
        "input_file": [*files_in, f["bin"]],
        "firmware": [*files_in, f["bin"], "/bin/ls"],
        "output_dir": [f["bin"], under_a_file, long_name],
        "output_file": [f["dir"], under_a_file, long_name],
        "eeprom": [f["dir"], f["bin"], f["ee8k"], under_a_file, "/dev/null"],
        "pty_link": [f["bin"], f["dir"], f["missing"] + "/link"],
        "target": [f["dir"], f["bin"], "socket://127.0.0.1:99999", "socket://127.0.0.1",
                   "socket://127.0.0.1:x"],
        # f["log"]: a CSV with other columns than a replay's
        "loadcell": ["udp://127.0.0.1:99999", "udp://127.0.0.1", "replay:" + f["missing"],
                     "replay:" + f["dir"], "replay:" + f["bin"], "replay:" + f["log"], f["dir"]],
        "host_port": ["127.0.0.1", "127.0.0.1:0", "127.0.0.1:99999", "127.0.0.1:x"],
        "dask_address": ["notaurl", "tcp://127.0.0.1", "tcp://127.0.0.1:99999",
                         "http://127.0.0.1:8786"],
        "name": ["a/b", "..", "x" * 200, "tab\there"],
        "address": ["999.0.0.1", "host.invalid", "::1"],
    }.get(kind, [])


# Arguments without a kind of their own: values that must be refused besides NOTHING_TAKES.
EXTRA = {
    "size": ["0"],
    "param": ["kx", "kx=nan", "kx=inf", "kx=-1", "mass=0", "kq=1"],
    "start": ["kp=nan", "kp", "kq=1"],
    "bounds": ["kp=nan:4", "kp=1:inf", "kp=4:1", "kp=1"],
    "tune_keys": ["kq", ","],
    "loop": ["wing"],
    "dof": ["q", "xyzq"],
    "source": ["gps", "hil,hil", ","],
    "columns": ["nope"],
    "column": ["nope"],
    "column_b": ["nope"],
    "ref_column": ["nope"],
    "bind": ["0.0.0.0"],
    "values": ["kp=nan", "kp=1e39", "kq=1", "kp", "source=gps", "failsafe_ms=99999999",
               "colour=red"],
    "spec": ["kx=nan", "kx=", "kq=1", "kx=1,inf", "=1"],
    "file": ["{dir}", "{missing}", "{bin}"],
    "reference": ["{dir}", "{missing}", "{bin}"],
    "loops": ["wing", ","],
    "scenarios": ["loop"],
    "baseline": ["{bin}", "{log}"],
    "inputs": ["{missing}", "{bin}", "{bin}/sub", "{dir}"],
    "action": ["bogus"],
    "flight": ["{log}"],
    "params": ["kq", ","],
    "identify": ["kq", ","],
    "sweep": ["kx=nan", "kx=", "kq=1", "kx=1,inf", "=1"],
    "axis": ["bogus"],
    "method": ["bogus"],
    "objective": ["bogus"],
}


def number_values(t: Number) -> list[str]:
    out = ["nan", "inf", "-inf", "1e308", "-1e308", "abc", "1,2"]
    if t.lo is not None:
        out.append(str(t.lo) if t.lo_open else str(t.lo - 1))
    if t.hi is not None:
        out.append(str(t.hi) if t.hi_open else str(t.hi + max(1, abs(t.hi))))
    if t.integer:
        out.append("1.5")
    return out


def vector_values(t: Vector) -> list[str]:
    n = t.n
    return ["nan", ",".join(["nan"] * n), ",".join(["inf"] * n), ",".join(["1e308"] * n),
            ",".join([str(2 * t.limit)] * n), ",".join(["1"] * (n + 1)), ",".join("a" * n)]


def corpus(action: argparse.Action, f) -> list[str]:
    t = action.type
    if isinstance(t, Number):
        values = number_values(t)
    elif isinstance(t, Vector):
        values = vector_values(t)
    else:
        assert t is None or hasattr(t, "kind"), \
            f"{action.dest}: give it a type from quadhil.cli.values (plain {t} takes nan, inf)"
        values = kind_values(getattr(t, "kind", None), f)
    extra = [v.format(**f) for v in EXTRA.get(action.dest, [])]
    return NOTHING_TAKES + values + extra


def commands() -> dict[str, argparse.ArgumentParser]:
    p = build_parser()
    sub = next(a for a in p._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def outcome(argv: list[str]):
    """(exit code or "work" or the escaped exception, stderr)."""
    err = io.StringIO()
    try:
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
            code = main(argv)
    except SystemExit as e:
        code = e.code
    except Work:
        code = "work"
    except BaseException as e:  # noqa: BLE001 - what would have been a traceback
        code = f"{type(e).__name__}: {e}"
    return code, err.getvalue()


@pytest.fixture
def no_work(monkeypatch):
    for name in ("step", "step_with_input", "serve"):
        monkeypatch.setattr(Emulator, name, work)
    monkeypatch.setattr(LockstepRun, "__init__", work)
    monkeypatch.setattr(cf, "run_pio", work)
    monkeypatch.setattr(cf, "flash", work)
    monkeypatch.setattr(ce, "RUNNER", work)


def test_every_command_has_a_base_invocation(files):
    assert set(bases(files)) == set(commands()), "add the new command to BASES"


def cases(name: str, parser: argparse.ArgumentParser, f):
    """(argument, bad value, argv) for every bad value of every argument of a command."""
    base, templates = bases(f)[name]
    for action in parser._actions:
        if action.nargs == 0 or isinstance(action, argparse._HelpAction):
            continue
        if action.option_strings:
            forms = [[*base, action.option_strings[0], "{}"]]
        else:
            assert action.dest in templates, f"{name} {action.dest}: add its templates to BASES"
            forms = templates[action.dest]
        for value in corpus(action, f):
            for form in forms:
                yield action, value, [name, *(value if a == "{}" else a for a in form)]


def names_it(err: str, action: argparse.Action, value: str) -> bool:
    """The message names the argument, its position, or the value (or a part of NAME=VALUE)."""
    return any(n in err for n in (*action.option_strings, action.dest, str(action.metavar),
                                  "argument ")) \
        or any(part and part[:30] in err for part in (value, *value.split("=")))


@pytest.mark.parametrize("name", sorted(commands()))
def test_bad_values_are_refused_before_any_work(name, files, no_work):
    base, _ = bases(files)[name]
    accepted, err = outcome([name, *base])
    assert accepted in ("work", 0, 1, 3), f"the base of {name} is refused: {accepted} {err}"
    wrong = []
    for action, value, argv in cases(name, commands()[name], files):
        code, err = outcome(argv)
        if code != 2 or "Traceback" in err or not names_it(err, action, value):
            wrong.append(f"{action.dest}={value[:60]!r} -> {str(code)[:160]!r}: "
                         f"{err.strip()[-160:]!r}")
    assert not wrong, f"{len(wrong)} bad values not refused cleanly:\n" + "\n".join(wrong)


def test_the_view_rate_is_checked_against_the_view_servers_range():
    from quadhil.view.server import RATE_RANGE
    assert (options.VIEW_RATE.lo, options.VIEW_RATE.hi) == RATE_RANGE
