"""`quadhil profile`: a scenario flown under the emulator with its cycle profiler on; every
cycle charged to the firmware function and the flash word it ran at, the flat profile per HIL
period and (--lines) its hottest source lines printed, both written as JSON."""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING

from quadhil import protocol
from quadhil.cli import options as opt
from quadhil.cli.errors import CliError
from quadhil.cli.run import parse_sources
from quadhil.cli.values import Number
from quadhil.pio import repo_root

if TYPE_CHECKING:           # the profiler's analysis loads pyelftools, the run the emulator
    from quadhil.analysis.source_lines import LineTable

TOP = Number("--top", 1, 10000, integer=True)
LINES = Number("--lines", 0, 100000, integer=True)


def register(sub) -> None:
    p = sub.add_parser("profile", help="the firmware's cycle profile per HIL period under the "
                                       "emulator: function, cycles mean/max, share, calls")
    p.add_argument("--axis", default="x", choices=opt.RUN_AXES,
                   help="the paper's step on this axis (default x: the HIL configuration, "
                        "position mode), or a hover")
    opt.add_step_options(p)
    p.add_argument("--source", help="state source set on the board before arming: "
                                    f"{', '.join(protocol.load().enum('source'))} (default: "
                                    "the board's config)")
    p.add_argument("--top", type=TOP, default=25,
                   help="functions printed, the most cycles first (default 25; the JSON has all)")
    p.add_argument("--lines", type=LINES, default=0, metavar="N",
                   help="also print the N hottest source lines, from the ELF's DWARF line "
                        "table (default 0: none; the JSON has all)")
    opt.add_dof_option(p)
    opt.add_plant_options(p)
    opt.add_board_image_options(p)
    opt.add_out_option(p, "JSON file of the profile (default runs/profile-SCENARIO.json)",
                       file=True)
    opt.add_json_option(p)
    p.set_defaults(func=cmd_profile)


def profile_run(elf, scenario, log: Path, lines: LineTable | None = None,
                **run_options) -> dict:
    """Fly scenario with the profiler on from boot; the profile of its flight's HIL periods,
    with their line profile by `lines` (empty without)."""
    from quadhil.analysis.profile import PeriodProfile
    from quadhil.analysis.source_lines import line_rows
    from quadhil.loop.lockstep import LockstepRun

    def sample(r) -> None:
        s = r.emu.stats()
        prof.sample(r.emu.profile_counts(), s["cycles"], s["sleep_cycles"])
        if lines and (not words or r.loop.steps == steps):  # the first and the last boundary
            words.append(r.emu.profile_word_cycles())

    run = LockstepRun(elf, scenario, log, on_step=sample, **run_options)
    steps = round(scenario.duration / run.dt)
    run.emu.profile_enable()
    prof = PeriodProfile(run.emu.profile_functions())
    word_rows, words = run.emu.profile_word_rows(), []
    run.run()
    report = prof.report({"scenario": scenario.name, "firmware": str(elf),
                          "firmware_sha256": run.log.meta["firmware_sha256"],
                          "period_cycles": round(run.dt * run.emu.frequency)})
    report["lines"] = line_rows(lines, words[-1] - words[0], word_rows, prof.names(),
                                prof.periods, report["busy_cycles"]["total"]) if lines else []
    return report


def cmd_profile(args) -> int:
    from quadhil.analysis.profile import format_table
    from quadhil.analysis.source_lines import LineInfoError, LineTable, SourceText, format_lines
    scenario = opt.build_scenario(args.axis, size=args.size, window=args.window, dof=args.dof,
                                  seed=args.seed, disturbances=opt.disturbances(args))
    source = parse_sources(args.source)
    if len(source) > 1:
        raise CliError("--source: profile flies one run: give a single source")
    elf = opt.elf_path(args)
    root = repo_root()
    try:
        lines = LineTable(elf, root)
    except LineInfoError as e:
        if args.lines:
            raise CliError(f"--lines: {e}") from None
        print(f"profile: no line profile: {e}", file=sys.stderr)
        lines = None
    params, board = opt.plant_params(args), opt.board_image(args)
    out = Path(args.out) if args.out else Path("runs") / f"profile-{scenario.name}.json"
    with tempfile.TemporaryDirectory(prefix="quadhil-profile-") as tmp:
        report = profile_run(elf, scenario, Path(tmp) / "run.csv", lines, plant_params=params,
                             board=board, source=source[0])
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=1) + "\n")
    if args.json:
        print(json.dumps(report, indent=1))
    else:
        print(format_table(report, args.top))
        if args.lines:
            print(format_lines(report["lines"], args.lines, SourceText(root)))
        print(f"profile: {out}")
    return 0
