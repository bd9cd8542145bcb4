"""A vehicle that leaves the HIL frame's range ends its run with one line naming the state, the
limit, the time and the log kept up to there; the log is whole and its sidecar says failed."""

import json
import re

import pytest

from quadhil import protocol
from quadhil.cli import main
from quadhil.loop.runlog import COLUMNS


def test_a_diverging_run_names_state_limit_time_and_the_kept_log(elf, tmp_path, capsys):
    # 10 kg is beyond what the rotors lift: the hover falls (z grows downwards) out of range
    out = tmp_path / "heavy"
    assert main(["sim", "--axis", "hover", "--param", "mass=10", "--factory", "--no-plot",
                 "--elf", str(elf), "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    csv = out / "hover.csv"
    limit = 32767 * protocol.load().scale["pos"]
    m = re.fullmatch(r"quadhil: error: state z = (\S+) is beyond the HIL frame's range "
                     r"\(\+-(\S+)\) at t = (\S+) s; the run stopped there and its log up to then "
                     rf"was kept in {re.escape(str(csv))}", err[0])
    assert m, err[0]
    z, shown_limit, t = (float(g) for g in m.groups())
    assert z > limit and shown_limit == pytest.approx(limit, rel=1e-3)
    data = csv.read_bytes()
    header, *rows = data.split(b"\r\n")[:-1]
    assert data.endswith(b"\r\n") and header.decode().split(",") == COLUMNS
    last = dict(zip(COLUMNS, rows[-1].decode().split(",")))
    assert float(last["t_s"]) == pytest.approx(t, abs=1e-3)
    assert float(last["z_m"]) == pytest.approx(z, rel=1e-3)
    meta = json.loads(csv.with_suffix(".json").read_text())
    assert meta["status"] == "failed" and meta["rows"] == len(rows)
    assert "state z" in meta["reason"]
