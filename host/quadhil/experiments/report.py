"""Reports of a set of runs: Markdown (plots as PNG files next to it) or one self-contained HTML
file (plots embedded). Inputs are run folders or run logs:

- a sweep folder (sweep.json, written by `quadhil sweep`): the paper-style table and the overlay;
- a tuning folder (tune.json, written by `quadhil tune`): start and tuned gains, costs, plots;
- any other folder: the run logs (*.csv) in it, plus sweep and tuning folders one level down;
- a run log CSV: its step metrics, the parameters from its JSON sidecar, its step plot.
"""

from __future__ import annotations

import json
import math
import shutil
import tempfile
from pathlib import Path

from quadhil import axes
from quadhil.analysis.metrics import settling_shown, shown, si_unit, step_metrics
from quadhil.board.gains import GAIN_KEYS
from quadhil.experiments.costs import step_cost
from quadhil.experiments.document import Doc
from quadhil.experiments.errors import ExperimentError
from quadhil.experiments.params import fmt_value
from quadhil.experiments.tune_report import TABLE_NOTE, table_rows


# --- inputs ------------------------------------------------------------------------------------

def _read_json(path: Path) -> dict:
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise ExperimentError(f"report: cannot read {path}: {e}") from None


def sidecar(csv_path: Path) -> dict:
    p = Path(csv_path).with_suffix(".json")
    return _read_json(p) if p.exists() else {}


def collect(inputs) -> list[tuple[str, Path]]:
    """[(kind, path)], kind "sweep" / "tune" (a folder) or "run" (a CSV), in input order, each
    once."""
    found: list[tuple[str, Path]] = []
    seen: set[Path] = set()

    def add(kind, p):
        key = p.resolve()
        if key not in seen:
            seen.add(key)
            found.append((kind, p))

    def folder(d: Path, top: bool) -> bool:
        if (d / "sweep.json").exists():
            add("sweep", d)
            return True
        if (d / "tune.json").exists():
            add("tune", d)
            return True
        if not top:
            return False
        any_found = False
        for csv_path in sorted(d.glob("*.csv")):
            if csv_path.with_suffix(".json").exists():
                add("run", csv_path)
                any_found = True
        for sub in sorted(p for p in d.iterdir() if p.is_dir()):
            any_found |= folder(sub, False)
        return any_found

    for raw in inputs:
        p = Path(raw)
        if not p.exists():
            raise ExperimentError(f"report: {p}: no such file or directory")
        if p.is_dir():
            if not folder(p, True):
                raise ExperimentError(f"report: {p}: no run logs (*.csv with a .json sidecar), "
                                      "sweep.json or tune.json in it")
        elif p.suffix.lower() == ".csv":
            add("run", p)
        else:
            raise ExperimentError(f"report: {p}: expected a run folder or a run log .csv")
    return found


# --- sections ------------------------------------------------------------------------------------

class _Assets:
    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.n = 0

    def path(self, name: str) -> Path:
        self.folder.mkdir(parents=True, exist_ok=True)
        self.n += 1
        safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in name)
        return self.folder / f"{self.n:02d}-{safe}"

    def copy(self, src: Path, name: str) -> Path:
        dst = self.path(name)
        shutil.copyfile(src, dst)
        return dst


def num(v, spec=".2f") -> str:
    if v is None or v == "":
        return "-"
    try:
        return format(float(v), spec)
    except (TypeError, ValueError):
        return str(v)


def sweep_section(doc: Doc, d: Path, assets: _Assets) -> None:
    m = _read_json(d / "sweep.json")
    if m.get("status") == "interrupted":
        raise ExperimentError(f"report: the sweep in {d} was interrupted ({m.get('reason')}); "
                              "run it again to report it")
    axis = m["axis"]
    ax = axes.get(axis)
    doc.h(1, f"{axis} step: {m['parameter']} sweep ({d})")
    doc.p(m.get("reference_note", ""))
    rows, bold = [], set()
    ok = [r for r in m["rows"] if r.get("comparison")]
    best = min(ok, key=lambda r: r["comparison"]["rmse"]) if ok else None
    for r in m["rows"]:
        c = r.get("comparison")
        if c is None:
            rows.append([r["trial"], fmt_value(r["value"]), "failed", "-", "-", "-"])
            continue
        if r is best:
            bold.add(len(rows))
        rows.append([r["trial"], fmt_value(r["value"]), num(c["rmse"] * ax.scale), num(c["r"]),
                     num(c["overshoot_a_pct"]), num(c["fmed_a_hz"])])
    if ok:
        c = ok[0]["comparison"]
        rows.append([m["reference_label"], "-", "-", "-", num(c["overshoot_b_pct"]),
                     num(c["fmed_b_hz"])])
    doc.table(["Trial", "Coefficient", f"RMSE ({ax.unit})", "R", "O (%)", "f_med (Hz)"], rows,
              bold, "Bold: lowest RMSE." if best else None)
    if m.get("plot") and (d / m["plot"]).exists():
        doc.img(assets.copy(d / m["plot"], f"sweep-{m['parameter']}.png"),
                f"{axis} step responses over the {m['parameter']} sweep")
    params = [["parameter", m["parameter"]], ["values", ", ".join(map(fmt_value, m["values"]))],
              ["step", _step_text(axis, m.get("step_size"))],
              ["flown", f"{num(m.get('duration_s'), 'g')} s (incl. 1 s lead)"],
              ["seed", str(m.get("seed"))],
              ["fixed parameters", ", ".join(f"{k}={fmt_value(v)}"
                                             for k, v in m.get("fixed_params", {}).items())
               or "none"],
              ["executor", str(m.get("executor", "-"))],
              ["wall time", f"{num(m.get('wall_s'), '.1f')} s"]]
    first = next((d / r["log"] for r in m["rows"] if (d / r["log"]).exists()), None)
    if first:
        params += _firmware_rows(sidecar(first))
    doc.table(["setting", "value"], params)
    if m.get("failures"):
        doc.p("Failures:")
        doc.items(m["failures"])


def tune_section(doc: Doc, d: Path, assets: _Assets) -> None:
    m = _read_json(d / "tune.json")
    loops = "+".join(m["loops"])
    doc.h(1, f"{loops} gains tuned on the {m['axis']} step ({d})")
    cost = f"RMSE to the recorded trace {m['reference']}" if m.get("reference") \
        else f"objective {m['objective']} (+ overshoot penalty)"
    if m.get("robust"):
        cost += (f", the {m['robust']['aggregate']} over the variation set "
                 f"({m['robust']['described']})")
    doc.p(f"{m['strategy']} tuning, {m['method']} with {cost}; {m['evaluations']} candidates "
          f"({m['runs']} closed-loop runs, budget {m['budget']} per stage), seed {m['seed']}, "
          f"{num(m['wall_s'], '.1f')} s on {m.get('executor', '-')}. Cost on the "
          f"{m['axis']} step {num(m['start_cost'], '.4f')} -> {num(m['best_cost'], '.4f')}.")
    bounds = {k: v for st in m["stages"] for k, v in st["bounds"].items()}
    rows = [[lp, k, num(m["start"][lp][k], ".5g"), num(m["best"][lp][k], ".5g"),
             (f"{num(bounds[f'{lp}.{k}'][0], '.4g')} .. {num(bounds[f'{lp}.{k}'][1], '.4g')}"
              if f"{lp}.{k}" in bounds else "fixed")] for lp in m["loops"] for k in GAIN_KEYS]
    doc.table(["loop", "gain", "start", "tuned", "bounds"], rows)
    doc.table(*table_rows(m["scenarios"], m["objective"]), note=TABLE_NOTE)
    if m.get("warnings"):
        doc.items(m["warnings"])
    for st in m["stages"]:
        if st["history"]:
            name = "+".join(st["loops"])
            doc.img(_cost_plot(st["history"], assets.path(f"tune-{name}-cost.png")),
                    f"{name} on the {st['axis']} step: cost per candidate (dots) and best so "
                    "far (line)")
    for scenario, png in m.get("plots", {}).items():
        if (d / png).exists():
            doc.img(assets.copy(d / png, f"tune-{scenario}.png"),
                    f"{scenario} step with the start and the tuned gains")


def _cost_plot(hist, out: Path) -> Path:
    from quadhil.analysis.plot import new_axes, save        # matplotlib: only when plotting
    fig, ax = new_axes("cost", "tuning progress")
    ax.set_xlabel("closed-loop run")
    ev = [h["eval"] for h in hist]
    cost = [h["cost"] for h in hist]
    best, so_far = [], math.inf
    for c in cost:
        so_far = min(so_far, c)
        best.append(so_far)
    ax.plot(ev, cost, "o", alpha=0.5, label="run")
    ax.plot(ev, best, "-", label="best so far")
    if max(cost) > 20 * min(cost) > 0:
        ax.set_yscale("log")
    ax.legend()
    return save(fig, out)


def _step_text(axis: str, size) -> str:
    if size is None:
        return axis
    ax = axes.get(axis)
    return f"{axis} {ax.display(float(size)):.4g} {ax.unit}"


def _firmware_rows(meta: dict) -> list[list[str]]:
    rows = []
    if meta.get("firmware_sha256"):
        rows.append(["firmware", f"{Path(str(meta.get('firmware', ''))).name} "
                                 f"(sha256 {meta['firmware_sha256'][:12]})"])
    if meta.get("quadhil_version"):
        rows.append(["quadhil", str(meta["quadhil_version"])])
    return rows


def run_metrics(log: Path, axis: str) -> dict:
    """A step run's record (metrics.step_metrics) and its normalized ITAE."""
    return {**step_metrics(log, axis), "itae": step_cost(log, axis)["itae"]}


def runs_section(doc: Doc, logs: list[Path], assets: _Assets) -> None:
    """A table of the runs and their step metrics, their plots (one overlay per axis), and
    each run's parameters from its sidecar."""
    doc.h(1, "Runs")
    by_axis: dict[str, list[Path]] = {}
    rows = []
    for log in logs:
        row, plotted = _run_row(log, sidecar(log))
        rows.append(row)
        if plotted:
            by_axis.setdefault(plotted, []).append(log)
    doc.table(["run", "step", "plant overrides", "gain overrides", "seed", "overshoot",
               "settling", "final error", "ITAE"], rows)
    _run_plots(doc, by_axis, assets)
    details = [_run_details(log, meta) for log in logs if (meta := sidecar(log))]
    if details:
        doc.p("Run parameters (from the JSON sidecars):")
        doc.items(details)


def _run_row(log: Path, meta: dict) -> tuple[list[str], str | None]:
    """The run's table row, and its step axis if its metrics could be computed."""
    axis = meta.get("step_axis")
    name = meta.get("name") or log.stem
    params = ", ".join(f"{k}={fmt_value(v)}" for k, v in
                       (meta.get("plant_overrides") or {}).items()) or "defaults"
    gains = ", ".join(f"{loop}: " + " ".join(f"{k}={v:.4g}" for k, v in g.items())
                      for loop, g in (meta.get("gain_overrides") or {}).items()) or "defaults"
    row = [name, _step_text(axis, meta.get("step_size")) if axis else meta.get(
        "scenario", "-"), params, gains, str(meta.get("seed", "-"))]
    if axis not in axes.AXES:
        return row + ["-", "-", "-", "-"], None
    try:
        mt = run_metrics(log, axis)
    except ValueError as e:
        return row + [f"error: {e}", "-", "-", "-"], None
    return row + [shown(axis, "overshoot_pct", mt["overshoot_pct"]), settling_shown(axis, mt),
                  shown(axis, f"final_error_{si_unit(axis)}", mt[f"final_error_{si_unit(axis)}"]),
                  num(mt["itae"], ".4f")], axis


def _run_plots(doc: Doc, by_axis: dict[str, list[Path]], assets: _Assets) -> None:
    from quadhil.analysis.plot import overlay_plot, step_plot      # matplotlib, as above
    for axis, group in by_axis.items():
        try:
            if len(group) == 1:
                png = step_plot(group[0], axis, assets.path(f"{group[0].stem}.png"))
                doc.img(png, f"{axis} step: {sidecar(group[0]).get('name') or group[0].stem}")
            else:
                labels = [(sidecar(g).get("name") or g.stem, g) for g in group]
                png = overlay_plot(labels, axis, assets.path(f"runs-{axis}.png"),
                                   title=f"{axis} steps")
                doc.img(png, f"{axis} steps: {', '.join(n for n, _ in labels)}")
        except ValueError as e:
            doc.p(f"{axis} plot: {e}")


def _run_details(log: Path, meta: dict) -> str:
    """One line of a run's parameters: plant, disturbances, free DOF, firmware, timing."""
    plant = meta.get("plant") or {}
    bits = [f"{meta.get('name') or log.stem}: {log}"]
    if plant:
        def vec(key):
            return "/".join(num(v, "g") for v in plant.get(key, []))
        bits.append(f"mass {num(plant.get('mass_kg'), 'g')} kg, inertia "
                    f"{vec('inertia_kgm2')} kg m^2, drag {vec('drag_force_Nspm')} N s/m, "
                    f"{vec('drag_moment_Nmsprad')} N m s/rad")
    dist = {k: v for k, v in (meta.get("disturbances") or {}).items()
            if k != "gust_tau" and v is not None and v not in (0, 0.0)
            and not (isinstance(v, list) and not any(v))}
    if dist:
        bits.append("disturbances " + ", ".join(f"{k}={v}" for k, v in dist.items()))
    if meta.get("free_dof"):
        bits.append(f"free DOF {meta['free_dof']}")
    bits += [f"{k} {v}" for k, v in _firmware_rows(meta)]
    if meta.get("wall_s") is not None and meta.get("duration_s"):
        bits.append(f"{num(meta['duration_s'], 'g')} s flown in {num(meta['wall_s'], '.2f')}"
                    " s wall")
    if meta.get("error"):
        bits.append(f"error: {meta['error']}")
    return "; ".join(bits)


def build_report(inputs, out, html_out: bool | None = None, title: str | None = None) -> Path:
    """Write the report for `inputs` to `out` (.md, or .html with html_out / an .html name).
    Markdown puts its PNGs in `<out stem>_files/` (replacing that report's earlier ones); HTML
    embeds them, drawn in a temporary folder, so it never touches a Markdown report's assets
    beside it."""
    out = Path(out)
    if html_out is None:
        html_out = out.suffix.lower() in (".html", ".htm")
    items = collect(inputs)
    out.parent.mkdir(parents=True, exist_ok=True)
    if html_out:
        assets_dir = Path(tempfile.mkdtemp(prefix="quadhil-report-"))
    else:
        assets_dir = out.parent / f"{out.stem}_files"
        if assets_dir.exists():
            shutil.rmtree(assets_dir)
    try:
        doc = _document(items, inputs, _Assets(assets_dir), title)
        out.write_text(doc.html() if html_out else doc.markdown(out.parent))
    finally:
        if html_out:
            shutil.rmtree(assets_dir, ignore_errors=True)
    return out


def _document(items, inputs, assets: _Assets, title: str | None) -> Doc:
    doc = Doc(title or "quadhil report")
    doc.p("Inputs: " + ", ".join(str(p) for p in inputs) + ". Metrics as in the paper (section "
          "II.C): traces truncated at motion onset, windowed per axis, resampled to 100 Hz; "
          "RMSE and Pearson R against the reference trace, overshoot O, median power "
          "frequency f_med.")
    runs = [p for k, p in items if k == "run"]
    for kind, p in items:
        if kind == "sweep":
            sweep_section(doc, p, assets)
        elif kind == "tune":
            tune_section(doc, p, assets)
    if runs:
        runs_section(doc, runs, assets)
    return doc
