"""What `quadhil check` reports of a baseline's verdicts: a text table, JUnit XML for CI
systems and Markdown for a pull request comment. Each names the gains flown now and in the
baseline (their source and digest) and the firmware, and values are shown as every command
shows a step record (metrics.shown)."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from quadhil.analysis.metrics import shown, si_unit
from quadhil.experiments.baseline import (BY_MAGNITUDE, HOVER, IMPROVED, REGRESSED, STATUSES,
                                          Flown, Row, Verdict)

HEADER = ("scenario", "metric", "baseline", "now", "pass while")
DIGEST = 12                 # hex digits of a sha256 shown


def num(v: float | None) -> str:
    return "never" if v is None else f"{v:.4g}"


def value(scenario: str, metric: str, v: float | None) -> str:
    """A metric's value as every output shows it: a step's through metrics.shown, a hover's
    deviations in m."""
    if scenario == HOVER:
        return "never" if v is None else f"{v:.4f} m"
    key = f"{metric}_{si_unit(scenario)}" if metric in ("final_error", "oscillation") else metric
    return shown(scenario, key, v)


def cells(r: Row) -> tuple[str, ...]:
    """The limit is one-sided: the value passes while it is at most baseline + tolerance (its
    magnitude, for the final error); anything passes a baseline that never settled."""
    if r.limit is None:
        limit = "any"
    else:
        bound = value(r.scenario, r.metric, r.limit).lstrip("+")
        limit = f"|{r.metric}| <= {bound}" if r.metric in BY_MAGNITUDE else f"<= {bound}"
    return (r.scenario, r.metric, value(r.scenario, r.metric, r.baseline),
            value(r.scenario, r.metric, r.now), limit)


def source(flown: Flown) -> str:
    """Where gains came from, with the digest of what was flown: "gain file tuned.json
    (gains 1a2b3c4d5e6f)"."""
    g = flown.gains_source
    kind = g.get("kind")
    where = {"factory": "factory defaults", "file": f"gain file {g.get('path')}",
             "eeprom": f"EEPROM image {g.get('path')}"}.get(kind, "unknown source")
    if kind == "eeprom" and g.get("note"):
        where += " (none yet: factory defaults)"
    digest = flown.gains_sha256[:DIGEST] if flown.gains_sha256 else "not recorded"
    return f"{where} (gains {digest})"


def firmware(now: Flown, base: Flown) -> str:
    fw = (now.firmware_sha256 or "unknown")[:DIGEST]
    if base.firmware_sha256 == now.firmware_sha256:
        return f"firmware {fw} (as the baseline's)"
    return f"firmware {fw} (baseline {(base.firmware_sha256 or 'not recorded')[:DIGEST]})"


def identity(v: Verdict) -> str:
    """What a verdict compared: gains now against the baseline's, and the firmware."""
    if v.now is None or v.base is None:
        return ""
    same = " (the same gains)" if v.now.gains_sha256 and \
        v.now.gains_sha256 == v.base.gains_sha256 else ""
    return (f"gains now {source(v.now)}, baseline {source(v.base)}{same}; "
            f"{firmware(v.now, v.base)}")


def verdict_line(v: Verdict) -> str:
    line = f"{v.scenario:8s} {v.status}"
    who = identity(v)
    return f"{line:26s} {who}" if who else line


def summary(verdicts: list[Verdict]) -> str:
    counts = {s: [v.scenario for v in verdicts if v.status == s] for s in STATUSES}
    return "; ".join(f"{s}: {len(n)}" + (f" ({', '.join(n)})" if n else "")
                     for s, n in counts.items())


def table(rows: list[Row]) -> str:
    lines = [HEADER, *(cells(r) for r in rows)]
    widths = [max(len(ln[i]) for ln in lines) for i in range(len(HEADER))]
    return "\n".join("  ".join(c.ljust(w) if i < 2 else c.rjust(w)
                               for i, (c, w) in enumerate(zip(ln, widths))).rstrip()
                     for ln in lines)


def text(verdicts: list[Verdict], rebaseline: str | None = None) -> str:
    """The verdict lines; the regressed metrics' table and plots; the improved metrics' table
    and, when nothing regressed, `rebaseline`: the command that makes these flights the
    baseline."""
    out = [verdict_line(v) for v in verdicts]
    bad = [r for v in verdicts for r in v.regressed]
    if bad:
        out += ["", "regressed:", table(bad), ""]
        out += [f"plot of {v.scenario}: {v.plot}" for v in verdicts if v.plot]
    better = [r for v in verdicts for r in v.improved]
    if better:
        out += ["", "improved:", table(better), ""]
        if rebaseline and not bad:
            out.append(f"to make these flights the baseline: {rebaseline}")
    return "\n".join(out + [summary(verdicts)]) + "\n"


def failure_message(v: Verdict) -> str:
    return "; ".join(f"{r.metric} = {value(r.scenario, r.metric, r.now)}, baseline "
                     f"{value(r.scenario, r.metric, r.baseline)}, pass while {cells(r)[4]}"
                     for r in v.regressed)


def junit(verdicts: list[Verdict], path: Path, seconds: float) -> Path:
    """One testcase per scenario; a regressed one carries a <failure> naming its metrics, every
    one its verdict and what it compared in system-out."""
    fails = sum(v.status == REGRESSED for v in verdicts)
    suite = ET.Element("testsuite", name="quadhil.check", tests=str(len(verdicts)),
                       failures=str(fails), errors="0", time=f"{seconds:.3f}")
    if verdicts and verdicts[0].now is not None:
        props = ET.SubElement(suite, "properties")
        v = verdicts[0]
        for name, text_ in (("gains", source(v.now)), ("baseline gains", source(v.base)),
                            ("firmware", firmware(v.now, v.base))):
            ET.SubElement(props, "property", name=name, value=text_)
    for v in verdicts:
        case = ET.SubElement(suite, "testcase", classname="quadhil.check", name=v.scenario)
        if v.status == REGRESSED:
            f = ET.SubElement(case, "failure", message=failure_message(v), type="regressed")
            f.text = table(list(v.regressed)) + (f"\nplot: {v.plot}" if v.plot else "")
        ET.SubElement(case, "system-out").text = "\n".join(
            x for x in (f"{v.status}; {identity(v)}",
                        table(list(v.improved)) if v.status == IMPROVED else "") if x)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    ET.ElementTree(suite).write(path, encoding="utf-8", xml_declaration=True)
    return Path(path)


def markdown(verdicts: list[Verdict], path: Path, rebaseline: str | None = None) -> Path:
    lines = ["## Flight baseline", "", summary(verdicts), ""]
    if verdicts and verdicts[0].now is not None:
        v = verdicts[0]
        lines += [f"- gains now: {source(v.now)}", f"- baseline gains: {source(v.base)}",
                  f"- {firmware(v.now, v.base)}", ""]
    lines += ["| " + " | ".join(HEADER + ("",)) + " |", "|" + "---|" * (len(HEADER) + 1)]
    for v in verdicts:
        for r in v.rows:
            mark = {"regressed": "**regressed**", "improved": "improved"}.get(r.change, "ok")
            lines.append("| " + " | ".join(cells(r) + (mark,)) + " |")
    lines += [f"\nPlot of {v.scenario}: `{v.plot}`" for v in verdicts if v.plot]
    if rebaseline and any(v.status == IMPROVED for v in verdicts) and \
            not any(v.status == REGRESSED for v in verdicts):
        lines += ["", f"To make these flights the baseline: `{rebaseline}`"]
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text("\n".join(lines) + "\n")
    return Path(path)
