"""What `quadhil check` reports of a baseline's verdicts: a text table, JUnit XML for CI
systems and Markdown for a pull request comment."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from quadhil.experiments.baseline import BIT_IDENTICAL, REGRESSED, WITHIN, Row, Verdict

HEADER = ("scenario", "metric", "baseline", "now", "limit")


def num(v: float | None) -> str:
    return "never" if v is None else f"{v:.4g}"


def cells(r: Row) -> tuple[str, ...]:
    """The limit is the band the value must stay in: baseline +- tolerance."""
    limit = "never" if r.baseline is None else \
        f"{num(r.baseline - r.tolerance)}..{num(r.baseline + r.tolerance)}"
    return (r.scenario, r.metric, num(r.baseline), num(r.now), limit)


def summary(verdicts: list[Verdict]) -> str:
    counts = {s: [v.scenario for v in verdicts if v.status == s]
              for s in (BIT_IDENTICAL, WITHIN, REGRESSED)}
    return "; ".join(f"{s}: {len(n)}" + (f" ({', '.join(n)})" if n else "")
                     for s, n in counts.items())


def table(rows: list[Row]) -> str:
    lines = [HEADER, *(cells(r) for r in rows)]
    widths = [max(len(ln[i]) for ln in lines) for i in range(len(HEADER))]
    return "\n".join("  ".join(c.ljust(w) if i < 2 else c.rjust(w)
                               for i, (c, w) in enumerate(zip(ln, widths))).rstrip()
                     for ln in lines)


def text(verdicts: list[Verdict]) -> str:
    out = [f"{v.scenario:8s} {v.status}" for v in verdicts]
    bad = [r for v in verdicts for r in v.regressed]
    if bad:
        out += ["", table(bad), ""]
        out += [f"plot of {v.scenario}: {v.plot}" for v in verdicts if v.plot]
    return "\n".join(out + [summary(verdicts)]) + "\n"


def failure_message(v: Verdict) -> str:
    return "; ".join(f"{r.metric} = {num(r.now)}, baseline {num(r.baseline)} "
                     f"+- {r.tolerance:g}" for r in v.regressed)


def junit(verdicts: list[Verdict], path: Path, seconds: float) -> Path:
    """One testcase per scenario; a regressed one carries a <failure> naming its metrics."""
    fails = sum(v.status == REGRESSED for v in verdicts)
    suite = ET.Element("testsuite", name="quadhil.check", tests=str(len(verdicts)),
                       failures=str(fails), errors="0", time=f"{seconds:.3f}")
    for v in verdicts:
        case = ET.SubElement(suite, "testcase", classname="quadhil.check", name=v.scenario)
        if v.status == REGRESSED:
            f = ET.SubElement(case, "failure", message=failure_message(v), type="regressed")
            f.text = table(list(v.regressed)) + (f"\nplot: {v.plot}" if v.plot else "")
        else:
            ET.SubElement(case, "system-out").text = v.status
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    ET.ElementTree(suite).write(path, encoding="utf-8", xml_declaration=True)
    return Path(path)


def markdown(verdicts: list[Verdict], path: Path) -> Path:
    lines = ["## Flight baseline", "", summary(verdicts), "",
             "| " + " | ".join(HEADER + ("",)) + " |", "|" + "---|" * (len(HEADER) + 1)]
    for v in verdicts:
        for r in v.rows:
            lines.append("| " + " | ".join(cells(r) + ("ok" if r.ok else "**regressed**",))
                         + " |")
    lines += [f"\nPlot of {v.scenario}: `{v.plot}`" for v in verdicts if v.plot]
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text("\n".join(lines) + "\n")
    return Path(path)
