"""`quadhil baseline` and `quadhil check`: flight-performance baselines that gate a change.
A baseline flies the paper's steps and a hover and keeps their metrics with tolerances; check
re-flies them with another ELF or gain file and fails (exit 1) only when a metric got worse by
more than its tolerance; one that got better is reported as improved, with the command that
makes the new flights the baseline."""

from __future__ import annotations

import argparse
import shlex
import time
from pathlib import Path

from quadhil.cli import options as opt
from quadhil.cli.errors import EXIT_FAIL
from quadhil.cli.values import InputFile, Number, OutputDir, OutputFile
from quadhil.experiments import baseline as bl

BASELINE_EPILOG = f"""\
examples:
  quadhil baseline --out flight-baseline.json               {', '.join(bl.DEFAULT_SCENARIOS)}
  quadhil baseline --out roll.json roll y                   other scenarios
  quadhil check flight-baseline.json --gains retuned.json   does the retune regress anything?

Every metric is lower-better (the final error by its magnitude): it regresses when it gets
worse than the baseline by more than its tolerance and improves when it gets better by more;
only a regression fails (exit 1). Edit a metric's "tolerance" in the file to widen or narrow
it. Scenarios: {', '.join(bl.NAMES)} (an axis name is that axis's
step as the paper flies it)."""


def register(sub) -> None:
    b = sub.add_parser("baseline", help="fly scenarios and write their metrics as a baseline",
                       epilog=BASELINE_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    b.add_argument("scenarios", nargs="*", metavar="SCENARIO",
                   help=f"default: {' '.join(bl.DEFAULT_SCENARIOS)}")
    b.add_argument("--out", required=True, metavar="FILE", type=OutputFile("--out"),
                   help="the baseline file to write")
    add_flight_options(b, "logs (default: baseline-logs/ beside --out)")
    b.set_defaults(func=cmd_baseline)

    c = sub.add_parser("check", help="re-fly a baseline's scenarios; exit 1 on a regression",
                       epilog=BASELINE_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    c.add_argument("baseline", type=InputFile("BASELINE"),
                   help="a file `quadhil baseline` wrote")
    add_flight_options(c, "logs and plots (default: check-logs/ beside the baseline)")
    c.add_argument("--junit", metavar="FILE", type=OutputFile("--junit"),
                   help="write the verdicts as JUnit XML")
    c.add_argument("--markdown", metavar="FILE", type=OutputFile("--markdown"),
                   help="write the verdicts as a Markdown table")
    c.set_defaults(func=cmd_check)


def add_flight_options(p: argparse.ArgumentParser, logs: str) -> None:
    opt.add_elf_option(p)
    opt.add_board_image_options(p)
    p.add_argument("--logs", metavar="DIR", type=OutputDir("--logs"), help=logs)
    p.add_argument("-j", "--jobs", type=Number("--jobs", lo=1, integer=True),
                   help="parallel runs (default: all cores)")


def cmd_baseline(args) -> int:
    from quadhil.experiments import baseline_report as report
    from quadhil.experiments.executors import make_executor
    out = Path(args.out)
    logs = Path(args.logs) if args.logs else out.parent / "baseline-logs"
    doc = bl.make(args.scenarios, opt.elf_path(args), opt.board_image(args), logs,
                  lambda: make_executor(args.jobs))
    bl.write(out, doc)
    for n, s in doc["scenarios"].items():
        print(f"{n:8s} " + ", ".join(f"{k} {report.value(n, k, m['value'])}"
                                  for k, m in s["metrics"].items()))
    print(f"wrote {out} ({len(doc['scenarios'])} scenarios, logs in {logs})")
    return 0


def cmd_check(args) -> int:
    from quadhil.experiments import baseline_report as report
    from quadhil.experiments.executors import make_executor
    path = Path(args.baseline)
    doc = bl.load(path)
    elf = opt.elf_path(args)
    logs = Path(args.logs) if args.logs else path.parent / "check-logs"
    start = time.monotonic()
    verdicts = bl.check(doc, elf, opt.board_image(args), logs, lambda: make_executor(args.jobs))
    seconds = time.monotonic() - start
    if bl.identity(elf)["firmware_sha256"] != doc.get("firmware_sha256"):
        print("firmware differs from the baseline's")
    again = rebaseline(args, path, list(doc["scenarios"]))
    print(report.text(verdicts, again), end="")
    print(f"checked {len(verdicts)} scenarios in {seconds:.1f} s")
    if args.junit:
        report.junit(verdicts, Path(args.junit), seconds)
    if args.markdown:
        report.markdown(verdicts, Path(args.markdown), again)
    return EXIT_FAIL if any(v.status == bl.REGRESSED for v in verdicts) else 0


def rebaseline(args, path: Path, scenarios: list[str]) -> str:
    """The `quadhil baseline` command that flies what this check flew into the baseline file."""
    argv = ["quadhil", "baseline", *scenarios, "--out", str(path)]
    if args.elf:
        argv += ["--elf", str(args.elf)]
    if args.factory:
        argv.append("--factory")
    elif args.gains:
        argv += ["--gains", str(args.gains)]
    if args.eeprom:
        argv += ["--eeprom", str(args.eeprom)]
    return shlex.join(argv)
