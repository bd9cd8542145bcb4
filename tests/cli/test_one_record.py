"""One x step, flown through every command that reports it (step, the API, baseline, a one-value
sweep, a tune on its start gains, report): the same scenario flies the same log everywhere, and
every output carries the same step figures, printed at the same precision."""

import hashlib
import json
import re

from quadhil import api, scenario
from quadhil.analysis.metrics import shown, step_metrics
from quadhil.cli import main as cli_main
from quadhil.experiments.params import plant_defaults

KEYS = ("overshoot_pct", "settling_time_s", "rise_time_s", "final_error_m", "rmse_m",
        "oscillation_m", "oscillating")


TIMING = ("fw_cycle_us", "fw_cycle_max_us")


def flown(path) -> str:
    """The hash of a log without its firmware-stopwatch columns."""
    rows = [r.split(",") for r in path.read_text().splitlines()]
    keep = [i for i, c in enumerate(rows[0]) if c not in TIMING]
    return hashlib.sha256("\n".join(",".join(r[i] for i in keep) for r in rows).encode()
                          ).hexdigest()


def cli_json(capsys, *argv):
    assert cli_main(list(argv)) == 0
    return json.loads(capsys.readouterr().out)


def test_every_command_flies_the_same_x_step_and_reports_the_same_figures(tmp_path, capsys):
    s = cli_json(capsys, "step", "x", "--factory", "--no-plot", "--json", "--out",
                 str(tmp_path / "step"))
    step_run = tmp_path / "step" / "step-x.csv"
    record = step_metrics(step_run, "x")
    logs = {}
    assert {k: s[k] for k in KEYS} == {k: record[k] for k in KEYS}

    flight = api.run(scenario.step("x"), out=tmp_path / "api")
    logs["api"] = flight.log
    m = flight.metrics()
    assert (m.overshoot_pct, m.settling_time_s, m.rise_time_s, m.final_error, m.oscillation,
            m.oscillating) == tuple(record[k] for k in KEYS if k != "rmse_m")

    assert cli_main(["baseline", "x", "--factory", "--out", str(tmp_path / "b.json"),
                     "--logs", str(tmp_path / "blogs")]) == 0
    capsys.readouterr()
    doc = json.loads((tmp_path / "b.json").read_text())
    logs["baseline"] = tmp_path / "blogs" / "x.csv"
    assert {k: v["value"] for k, v in doc["scenarios"]["x"]["metrics"].items()} == \
        {"overshoot_pct": record["overshoot_pct"], "settling_time_s": record["settling_time_s"],
         "rise_time_s": record["rise_time_s"], "final_error": record["final_error_m"],
         "oscillation": record["oscillation_m"]}

    kx = f"kx={plant_defaults()['kx']!r}"
    assert cli_main(["sweep", kx, "--axis", "x", "--reference", str(step_run), "--factory",
                     "--jobs", "1", "--quiet", "--no-plot", "--out", str(tmp_path / "sw")]) == 0
    table = capsys.readouterr().out
    sweep = json.loads((tmp_path / "sw" / "sweep.json").read_text())
    row = sweep["rows"][0]
    logs["sweep"] = tmp_path / "sw" / row["log"]
    assert row["comparison"]["overshoot_a_pct"] == record["overshoot_pct"]
    assert f"{record['overshoot_pct']:.2f}" in table

    assert cli_main(["tune", "--axis", "x", "--no-write", "--factory", "--budget", "2", "-j",
                     "1", "-q", "--out", str(tmp_path / "t")]) == 0
    tune_text = capsys.readouterr().out
    tune = json.loads((tmp_path / "t" / "tune.json").read_text())
    start = tune["scenarios"][0]["start"]
    logs["tune"] = tmp_path / "t" / "start.csv"
    assert {k: start[k] for k in KEYS} == {k: record[k] for k in KEYS}
    start_line = next(ln for ln in tune_text.splitlines() if re.match(r"x\s+start\s", ln))
    for k in KEYS[:5]:
        assert shown("x", k, record[k]) in start_line, (k, start_line)

    assert cli_main(["report", str(step_run), "--out", str(tmp_path / "r" / "report.md")]) == 0
    capsys.readouterr()
    report = (tmp_path / "r" / "report.md").read_text()
    run_row = next(ln for ln in report.splitlines() if ln.startswith("| step-x |"))
    for k in ("overshoot_pct", "settling_time_s", "final_error_m"):
        assert shown("x", k, record[k]) in run_row, (k, run_row)

    # One scenario definition: every command flew the same rows. Only the firmware's own
    # stopwatch may differ: tune sends the tuned loop's gains at boot, which moves when its
    # cycles fall (fw_cycle_us, fw_cycle_max_us), not what is flown.
    assert {name: flown(p) for name, p in logs.items()} == \
        {name: flown(step_run) for name in logs}
