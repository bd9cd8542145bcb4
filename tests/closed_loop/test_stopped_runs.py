"""A run stopped by SIGINT or SIGTERM ends as at Ctrl-C: exit 130 or 143 without a traceback, its
CSV whole (the header, then complete rows only) and its sidecar marked interrupted with the
signal, the row count and the last row's time; a real-time run disarms the board. Also a run
stopped in its first moments, Ctrl-C while the command is still starting, and a closed stdout."""

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from quadhil import scenario
from quadhil.cli import Interrupted, stop_on_signals
from quadhil.loop.realtime import RealtimeRun
from quadhil.loop.runlog import COLUMNS
from realtime_fakes import FakeCell, armed

QUADHIL = [sys.executable, "-m", "quadhil.cli"]
EXIT = {signal.SIGINT: 130, signal.SIGTERM: 143}


def sim(elf, out: Path, speed: float | None = None) -> subprocess.Popen:
    """A 60 s hover, paced at `speed` x real time (default: as fast as possible)."""
    pace = ["--speed", str(speed)] if speed else []
    return subprocess.Popen([*QUADHIL, "sim", "--axis", "hover", "--window", "60", *pace,
                             "--elf", str(elf), "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def wait_for(condition, timeout: float = 30.0, poll: float = 0.01) -> None:
    end = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < end, "timed out"
        time.sleep(poll)


def stop(p: subprocess.Popen, sig: int, sent_by: float | None = None) -> None:
    """Send sig (by the monotonic time sent_by, if given); the command ends as interrupted."""
    p.send_signal(sig)
    assert sent_by is None or time.monotonic() < sent_by
    _, err = p.communicate(timeout=30)
    assert "Traceback" not in err, err
    assert p.returncode == EXIT[sig], err
    assert f"interrupted ({sig.name})" in err


def check_log(csv: Path, reason: str) -> list[bytes]:
    """The CSV's header and whole rows, and the sidecar that counts them; returns the rows."""
    data = csv.read_bytes()
    assert data.endswith(b"\r\n"), data[-80:]
    header, *rows = data.split(b"\r\n")[:-1]
    assert header.decode().split(",") == COLUMNS
    assert all(row.count(b",") == len(COLUMNS) - 1 for row in rows)
    meta = json.loads(csv.with_suffix(".json").read_text())
    assert (meta["status"], meta["reason"], meta["rows"]) == ("interrupted", reason, len(rows))
    if rows:
        assert meta["last_t_s"] == pytest.approx(float(rows[-1].split(b",")[0]), rel=1e-5)
    else:
        assert meta["last_t_s"] is None
    return rows


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_mid_run_closes_and_marks_the_log(elf, tmp_path, sig):
    csv = tmp_path / "hover.csv"
    # paced, so the signal lands mid-run: unpaced, a fast machine flies the 60 s in under one
    p = sim(elf, tmp_path, speed=20)
    wait_for(lambda: csv.exists() and csv.read_bytes().count(b"\n") > 100)
    stop(p, sig)
    rows = check_log(csv, sig.name)
    assert 100 <= len(rows) < 61 / 0.008


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_as_the_run_starts_leaves_a_header(elf, tmp_path, sig):
    csv = tmp_path / "hover.csv"
    p = sim(elf, tmp_path)
    wait_for(csv.exists, poll=0.002)
    stop(p, sig, sent_by=time.monotonic() + 0.3)      # in the run's first 0.3 s
    check_log(csv, sig.name)


def test_ctrl_c_while_starting_is_quiet(tmp_path):
    p = subprocess.Popen([*QUADHIL, "sim", "--out", str(tmp_path)], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    time.sleep(0.1)                 # the start-up's imports take about that
    stop(p, signal.SIGINT)
    # Stopped before its log opened, or after: then the log says so.
    for sidecar in tmp_path.glob("*.json"):
        assert json.loads(sidecar.read_text())["status"] == "interrupted"


def test_a_closed_stdout_ends_quietly(tmp_path):
    p = subprocess.Popen([*QUADHIL, "config", "get", "--eeprom", str(tmp_path / "ee.bin")],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    p.stdout.close()                # like `| head -1` that has already exited
    _, err = p.communicate(timeout=60)
    assert p.returncode == 128 + signal.SIGPIPE
    # Nothing but the board's own warnings (it flies an erased EEPROM).
    assert all(line.startswith(b"quadhil: warning: ") for line in err.splitlines()), err


def test_sigterm_disarms_a_realtime_run_and_marks_its_log(board, tmp_path):
    log = tmp_path / "rt.csv"
    run = RealtimeRun(board, FakeCell(), scenario.hover(10.0), log)
    threading.Timer(2.0, os.kill, (os.getpid(), signal.SIGTERM)).start()
    with stop_on_signals(), pytest.raises(Interrupted):
        run.run()
    assert not armed(board)
    assert len(check_log(log, "SIGTERM")) > 10
