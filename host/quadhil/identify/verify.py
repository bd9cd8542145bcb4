"""The paper's verification (section III) as one run: the HIL simulation flies the same step as
a measured trace, optionally with coefficients identified from the measured flight or swept one
at a time, and each run is compared with the measurement - RMSE, R, O, f_med in the layout of
Tables 2-5 - with the overlay plot, in Markdown (and HTML)."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from quadhil.analysis import metrics
from quadhil.analysis.plot import overlay_plot
from quadhil.experiments import run_sweep
from quadhil.experiments.costs import axis_trace, load_reference, step_scenario
from quadhil.experiments.document import Doc
from quadhil.experiments.params import SweepSpec, fmt_value
from quadhil.identify import SEGMENT_S, fit, flightlog, replay
from quadhil.identify.confirm import body_overrides
from quadhil.identify.report import comparison_table
from quadhil.loop.lockstep import LockstepRun


@dataclass
class Verification:
    axis: str
    rows: list          # (trial, coefficient, metrics.Comparison, log path)
    identified: fit.FitResult | None
    files: dict[str, Path]

    @property
    def best(self):
        return min(self.rows, key=lambda r: r[2].rmse)


def verify(measured: Path, axis: str, out_dir: Path, elf: str, ref_column: str | None = None,
           identify: list[str] | None = None, sweep: SweepSpec | None = None,
           size: float | None = None, window: float | None = None, html: bool = False,
           segment_s: float = SEGMENT_S, executor=None, board=None) -> Verification:
    """board: the emulated board's image the runs fly (board.image.BoardImage; default the
    project's, as every run's)."""
    from quadhil.board.image import default_board
    board = board or default_board()
    measured = Path(measured)
    ref = load_reference(measured, axis, ref_column).trace
    log = flightlog.load(measured) if identify else None
    scenario = step_scenario(axis, size, window, 0)
    out_dir.mkdir(parents=True, exist_ok=True)
    target = scenario.setpoint_at(scenario.duration)
    goal = getattr(target, axis)
    rows = []

    def fly(label: str, coefficient: str, values: dict) -> None:
        path = out_dir / f"hil-{label}.csv"
        LockstepRun(elf, scenario, path, plant_params=body_overrides(values), board=board).run()
        rows.append((label, coefficient, metrics.compare(axis_trace(path, axis), ref, axis,
                                                         target=goal), path))

    fly("default", "defaults", {})
    result = None
    if identify:
        rp = replay.Replay(log, log.input_kind(None), segment_s)
        result = fit.identify(rp, identify, replay.defaults())
        fly("identified", ", ".join(f"{e.name}={e.value:.4g}" for e in result.estimates
                                    if e.identifiable), result.values)
    if sweep is not None:
        res = run_sweep(sweep, axis, out_dir / "sweep", reference=measured,
                        ref_column=ref_column, size=size, window=window, elf=elf,
                        executor=executor, progress=False, plot=False, board=board)
        rows += [(f"{sweep.label} {r.trial}", fmt_value(r.value), r.comparison, Path(r.log))
                 for r in res.rows if r.comparison is not None]
    files = _write(measured, axis, out_dir, rows, result, html)
    return Verification(axis, rows, result, files)


def _write(measured: Path, axis: str, out_dir: Path, rows, result, html: bool) -> dict:
    png = overlay_plot([(f"{t} ({k})", p) for t, k, _, p in rows], axis, out_dir / "overlay.png",
                       reference=measured, title=f"{axis} step: HIL against {measured.name}")
    doc = Doc(f"Verification: {measured.name}, {axis} step")
    doc.p(f"The HIL simulation (the firmware under the emulator, the host's dynamics) flew the "
          f"paper's {axis} step; each run is compared with {measured.name} after the paper's "
          "preprocessing (motion onset, window, 100 Hz). Bold: the lowest RMSE.")
    table = [(t, k, c) for t, k, c, _ in rows]
    best = min(range(len(rows)), key=lambda i: rows[i][2].rmse)
    doc.table(*comparison_table(table), bold={best})
    if result is not None:
        doc.h(1, "Identified from the measured flight")
        doc.items([f"{e.name} = {e.value:.4g}" + ("" if e.identifiable else
                                                  f" (not identifiable: {e.reason})")
                   for e in result.estimates] + result.warnings)
    doc.img(png, f"{axis} step: the HIL runs and the measurement")
    md = out_dir / "verify.md"
    md.write_text(doc.markdown(out_dir))
    files = {"markdown": md, "overlay": png}
    if html:
        files["html"] = out_dir / "verify.html"
        files["html"].write_text(doc.html())
    summary = {"axis": axis, "measured": str(measured),
               "rows": [{"trial": t, "coefficient": k, **c.to_row(), "log": str(p)}
                        for t, k, c, p in rows],
               "best": rows[best][0],
               "identified": ({e.name: e.as_dict() for e in result.estimates}
                              if result is not None else None)}
    files["json"] = out_dir / "verify.json"
    files["json"].write_text(json.dumps(summary, indent=2, default=str) + "\n")
    return files
