"""`quadhil baseline` and `quadhil check`: a baseline of the default gains passes its own check
bit-identically, a halved pitch kp regresses named metrics (table, JUnit XML, Markdown, plot),
the factory gains checked against the halved kp's baseline pass as improved with the command
that re-baselines, every output names the gains of both and the firmware, tolerances edited in
the file count, and bad input exits 2 with one line."""

import json
import re
import xml.etree.ElementTree as ET

import pytest

from quadhil.board import gain_file, gains
from quadhil.cli import main
from quadhil.experiments import baseline as bl


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """The default baseline, flown with factory gains (a missing EEPROM image)."""
    d = tmp_path_factory.mktemp("baseline")
    assert main(["baseline", "--out", str(d / "b.json"), "--eeprom", str(d / "none.bin")]) == 0
    return d


def check(made, *args, baseline="b.json"):
    return main(["check", str(made / baseline), "--eeprom", str(made / "none.bin"), *args])


def test_the_baseline_holds_metrics_hashes_tolerances_and_identity(made):
    doc = json.loads((made / "b.json").read_text())
    assert list(doc["scenarios"]) == list(bl.DEFAULT_SCENARIOS)
    assert doc["format"] == bl.FORMAT and doc["protocol_sha256"] == bl.protocol_sha256()
    assert len(doc["firmware_sha256"]) == 64
    pitch = doc["scenarios"]["pitch"]
    assert len(pitch["log_sha256"]) == 64 and pitch["trace"]["pitch_rad"]
    assert set(pitch["metrics"]) == set(bl.STEP_METRICS)
    assert pitch["metrics"]["overshoot_pct"]["tolerance"] == bl.TOLERANCES["overshoot_pct"]
    assert set(doc["scenarios"]["hover"]["metrics"]) == set(bl.HOVER_METRICS)


def test_the_same_firmware_and_gains_pass_bit_identically(made, capsys):
    assert check(made, "--junit", str(made / "ok.xml")) == 0
    out = capsys.readouterr().out
    assert "bit-identical: 5" in out and "regressed: 0" in out
    suite = ET.parse(made / "ok.xml").getroot()
    assert suite.tag == "testsuite" and suite.get("failures") == "0"
    assert len(suite.findall("testcase")) == 5 and not suite.findall(".//failure")


@pytest.fixture(scope="module")
def half_kp(made):
    g = gains.default_gains()
    g["pitch"]["kp"] /= 2
    return gain_file.write(made / "half-kp.json", g)


def test_a_halved_pitch_kp_regresses_and_names_the_metrics(made, half_kp, capsys):
    code = check(made, "--gains", str(half_kp), "--junit", str(made / "bad.xml"),
                 "--markdown", str(made / "bad.md"), "--logs", str(made / "bad"))
    assert code == 1
    out = capsys.readouterr().out
    verdict = next(ln for ln in out.splitlines() if ln.startswith("pitch    "))
    assert re.match(r"pitch +regressed +gains now gain file .*half-kp\.json "
                    r"\(gains [0-9a-f]{12}\), baseline EEPROM image .*none\.bin \(none yet: factory defaults\) "
                    r"\(gains [0-9a-f]{12}\); firmware [0-9a-f]{12} \(as the baseline's\)$",
                    verdict), verdict
    table = out.split("regressed:\n", 1)[1]
    regressed = {m.group(1) for m in re.finditer(r"^pitch +(\w+) ", table, re.M)}
    # On the pitch stand the softer loop rises slower, and its unstable plant overshoots more
    # (13.7 -> 30.2 %)
    assert {"overshoot_pct", "rise_time_s"} <= regressed, out
    assert re.search(r"^pitch +overshoot_pct +13\.70 % +[23]\d\.\d\d % +<= 15\.70 %$", table,
                     re.M), out
    # The yaw step never pitches (pitch exactly 0 throughout): the pitch gain can move at most
    # its timing columns, within tolerance (bit-identical on the current firmware)
    assert "yaw      bit-identical" in out or "yaw      within tolerance" in out, out
    assert (made / "bad" / "pitch-regressed.png").stat().st_size > 1000

    suite = ET.parse(made / "bad.xml").getroot()
    cases = {c.get("name"): c for c in suite.findall("testcase")}
    assert set(cases) == set(bl.DEFAULT_SCENARIOS)
    failure = cases["pitch"].find("failure")
    assert failure is not None and "overshoot_pct" in failure.get("message")
    assert cases["yaw"].find("failure") is None
    assert int(suite.get("failures")) == sum(c.find("failure") is not None
                                             for c in cases.values())
    md = (made / "bad.md").read_text()
    assert "| pitch | overshoot_pct | 13.70 % |" in md and "**regressed**" in md
    assert re.search(r"^- gains now: gain file .*half-kp\.json \(gains [0-9a-f]{12}\)$", md, re.M)
    props = {p.get("name"): p.get("value") for p in suite.iter("property")}
    assert "half-kp.json" in props["gains"] and "factory defaults" in props["baseline gains"]
    assert props["firmware"].endswith("(as the baseline's)")


def test_a_better_tune_passes_as_improved_and_says_how_to_rebaseline(made, half_kp, capsys):
    soft = made / "soft.json"
    assert main(["baseline", "pitch", "--out", str(soft), "--gains", str(half_kp),
                 "--eeprom", str(made / "none.bin"), "--logs", str(made / "soft")]) == 0
    capsys.readouterr()
    code = main(["check", str(soft), "--factory", "--logs", str(made / "better"),
                 "--junit", str(made / "better.xml"), "--markdown", str(made / "better.md")])
    out = capsys.readouterr().out
    assert code == 0, out
    assert re.match(r"pitch +improved +gains now factory defaults \(gains [0-9a-f]{12}\), "
                    r"baseline gain file .*half-kp\.json", out), out
    table = out.split("improved:\n", 1)[1]
    assert re.search(r"^pitch +overshoot_pct +[23]\d\.\d\d % +13\.70 % +<= [23]\d\.\d\d %$",
                     table, re.M), out
    assert f"to make these flights the baseline: quadhil baseline pitch --out {soft} " \
           "--factory" in out
    assert "improved: 1 (pitch)" in out and "regressed: 0" in out
    suite = ET.parse(made / "better.xml").getroot()
    assert suite.get("failures") == "0" and not suite.findall(".//failure")
    assert suite.find(".//system-out").text.startswith("improved; gains now factory defaults")
    md = (made / "better.md").read_text()
    assert "| improved |" in md and "To make these flights the baseline:" in md


def test_tolerances_edited_in_the_file_are_the_limits(made, half_kp, capsys):
    doc = json.loads((made / "b.json").read_text())
    doc["scenarios"] = {"pitch": doc["scenarios"]["pitch"]}
    for m in doc["scenarios"]["pitch"]["metrics"].values():
        m["tolerance"] = 1.0e3
    bl.write(made / "loose.json", doc)
    assert check(made, "--gains", str(half_kp), "--logs", str(made / "loose"),
                 baseline="loose.json") == 0
    assert "within tolerance: 1 (pitch)" in capsys.readouterr().out


def edited(made, name, change):
    doc = json.loads((made / "b.json").read_text())
    change(doc)
    (made / name).write_text(json.dumps(doc))
    return name


@pytest.mark.parametrize("name, change, says", [
    ("version.json", lambda d: d.update(version=2), "format version 2"),
    ("format.json", lambda d: d.update(format="other"), "not a flight baseline"),
    ("protocol.json", lambda d: d.update(protocol_sha256="0" * 64), "another protocol.toml"),
    ("scenario.json", lambda d: d["scenarios"].update(loop=d["scenarios"]["x"]),
     "unknown scenario 'loop'"),
    ("metric.json", lambda d: d["scenarios"]["x"]["metrics"].update(itae={"value": 1,
                                                                          "tolerance": 1}),
     "x: unknown metric 'itae'"),
    ("tolerance.json", lambda d: d["scenarios"]["x"]["metrics"]["rise_time_s"].update(
        tolerance=-1), "x.rise_time_s: expected"),
])
def test_a_bad_baseline_exits_2_with_one_line(made, capsys, name, change, says):
    assert check(made, baseline=edited(made, name, change)) == 2
    err = capsys.readouterr().err
    assert says in err and err.count("\n") == 1


def test_malformed_files_and_unknown_scenarios_exit_2(made, capsys):
    (made / "broken.json").write_text("{not json")
    assert check(made, baseline="broken.json") == 2
    assert "not a JSON baseline" in capsys.readouterr().err
    assert check(made, baseline="missing.json") == 2
    assert "cannot read" in capsys.readouterr().err
    assert main(["baseline", "--out", str(made / "x.json"), "pitch", "loop"]) == 2
    err = capsys.readouterr().err
    assert "unknown scenario 'loop'" in err and err.count("\n") == 1
    assert not (made / "x.json").exists()
    assert check(made, "--elf", str(made / "no.elf")) == 2
    assert "no.elf not found" in capsys.readouterr().err
