"""Flight-performance baselines that gate a change: fly a set of scenarios, keep each one's
metrics with a tolerance, its log's hash and a thinned trace, with the firmware, protocol and
gains identity; later re-fly them (another ELF, another gain file) and judge every metric.

A baseline file is JSON (FORMAT, VERSION); a metric's "tolerance" may be edited by hand. Every
metric has a direction (all of them: lower is better, the final error by its magnitude): one
that got worse by more than its tolerance regressed, one that got better by more improved, and
only a regression fails. None (never settled, never rose) is the worst value. Runs fly on an
executor; metrics are the step record of each log (analysis.metrics.step_metrics)."""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING

from quadhil import __version__, axes, files, scenario
from quadhil.experiments.errors import ExperimentError

if TYPE_CHECKING:           # the flights load numpy and the emulator; the CLI's parser does not
    from quadhil import api

FORMAT = "quadhil-flight-baseline"
VERSION = 1
HOVER = "hover"
# The paper's steps (pitch, yaw, z, x) and a hover.
DEFAULT_SCENARIOS = ("pitch", "yaw", "z", "x", HOVER)
NAMES = (*axes.NAMES, HOVER)
STEP_METRICS = ("overshoot_pct", "settling_time_s", "rise_time_s", "final_error", "oscillation")
HOVER_METRICS = ("max_dev_m", "final_dev_m")
# Judged by magnitude (a final error of -0.02 is as good as +0.02); every metric is lower-better.
BY_MAGNITUDE = ("final_error",)
# Default tolerances: what a firmware change may move a metric before it counts as a regression.
TOLERANCES = {"overshoot_pct": 2.0, "settling_time_s": 0.2, "rise_time_s": 0.1,
              "max_dev_m": 0.02, "final_dev_m": 0.02}
TRACE_EVERY = 5             # rows kept of the log for the baseline's trace: 25 Hz of 125 Hz

BIT_IDENTICAL, WITHIN, IMPROVED, REGRESSED = ("bit-identical", "within tolerance", "improved",
                                              "regressed")
STATUSES = (BIT_IDENTICAL, WITHIN, IMPROVED, REGRESSED)


def scenario_of(name: str) -> scenario.Scenario:
    if name == HOVER:
        return scenario.hover()
    if name not in axes.AXES:
        raise ExperimentError(f"unknown scenario {name!r}; expected one of {', '.join(NAMES)}")
    return scenario.step(name)


def metric_names(name: str) -> tuple[str, ...]:
    return HOVER_METRICS if name == HOVER else STEP_METRICS


def tolerance(name: str, metric: str) -> float:
    """final_error's default is half the axis's settling band, oscillation's half the swing
    that counts as oscillating (metrics.OSCILLATION_FRACTION of the step), in the SI unit."""
    from quadhil.analysis import metrics
    if metric == "final_error":
        return axes.get(name).settle_band / 2
    if metric == "oscillation":
        return metrics.OSCILLATION_FRACTION / 2 * axes.get(name).step_size
    return TOLERANCES[metric]


def figures(flight: api.Flight, name: str) -> dict[str, float | None]:
    import numpy as np
    if name != HOVER:
        m = flight.metrics(name)
        return {k: getattr(m, k) for k in STEP_METRICS}
    dev = np.sqrt(sum((flight[f"{c}_m"] - flight[f"sp_{c}_m"]) ** 2 for c in "xyz"))
    return {"max_dev_m": float(dev.max()), "final_dev_m": float(dev[-1])}


def protocol_sha256() -> str:
    return hashlib.sha256(resources.files("quadhil").joinpath("protocol.toml").read_bytes()
                          ).hexdigest()


def identity(elf: Path) -> dict:
    return {"firmware_sha256": hashlib.sha256(Path(elf).read_bytes()).hexdigest(),
            "protocol_sha256": protocol_sha256(), "quadhil_version": __version__}


def gains_sha256(gains: dict) -> str:
    """The digest of the gains a board flew (loop -> gain -> value, as its sidecar holds them):
    equal gains, equal digests, whatever file or image they came from."""
    return hashlib.sha256(json.dumps(gains, sort_keys=True).encode()).hexdigest()


@dataclass(frozen=True)
class Flown:
    """What a set of flights flew: where the gains came from (BoardImage.describe), the digest
    of the gains the board reported at boot, the firmware's sha256."""
    gains_source: dict
    gains_sha256: str | None
    firmware_sha256: str | None

    @classmethod
    def of(cls, flight: api.Flight) -> "Flown":
        meta = flight.sidecar
        gains = meta.get("gains")
        return cls(meta.get("gains_source") or {}, gains_sha256(gains) if gains else None,
                   meta.get("firmware_sha256"))

    @classmethod
    def of_baseline(cls, doc: dict) -> "Flown":
        return cls(doc.get("gains_source") or {}, doc.get("gains_sha256"),
                   doc.get("firmware_sha256"))


@dataclass(frozen=True)
class Job:
    name: str
    elf: str
    board: object           # board.image.BoardImage
    out: str


def fly(job: Job) -> str:
    """One scenario on a worker; the log's path."""
    from quadhil import api
    return str(api.run(scenario_of(job.name), board=job.board, elf=job.elf,
                       out=Path(job.out) / f"{job.name}.csv").log)


def fly_all(names, elf: Path, board, out: Path, executor=None) -> dict[str, api.Flight]:
    from quadhil import api
    from quadhil.experiments.executors import opened
    jobs = [Job(n, str(elf), board, str(out)) for n in names]
    with opened(executor) as ex:
        logs = ex.map(fly, jobs)
    return {n: api.Flight(log) for n, log in zip(names, logs)}


def _trace(flight: api.Flight, name: str) -> dict | None:
    if name == HOVER:
        return None
    col = axes.get(name).column
    return {"t_s": flight.t[::TRACE_EVERY].tolist(), col: flight[col][::TRACE_EVERY].tolist()}


def make(names, elf: Path, board, out: Path, executor=None) -> dict:
    """The baseline document of flying `names` (scenario names) with this ELF and board image;
    logs go to `out`."""
    names = list(dict.fromkeys(names or DEFAULT_SCENARIOS))
    for n in names:
        scenario_of(n)
    flights = fly_all(names, elf, board, out, executor)
    scenarios = {}
    for n, f in flights.items():
        scenarios[n] = {"log_sha256": f.sha256, "trace": _trace(f, n),
                        "metrics": {k: {"value": v, "tolerance": tolerance(n, k)}
                                    for k, v in figures(f, n).items()}}
    flown = Flown.of(next(iter(flights.values())))
    return {"format": FORMAT, "version": VERSION, **identity(elf),
            "gains_source": board.describe(), "gains_sha256": flown.gains_sha256,
            "scenarios": scenarios}


def write(path: Path, doc: dict) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    files.write_atomic(path, (json.dumps(doc, indent=1) + "\n").encode())
    return path


def _number(v) -> bool:
    return files.finite(v)


def load(path: Path) -> dict:
    """A baseline file, checked: format and version, this protocol, known scenarios and
    metrics, numeric values and non-negative tolerances; an ExperimentError names the item."""
    try:
        doc = files.load_json(path, "a JSON baseline")
    except OSError as e:
        raise ExperimentError(f"{path}: cannot read: {e.strerror or e}") from None
    except files.Refused as e:
        raise ExperimentError(str(e)) from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise ExperimentError(f"{path}: not a flight baseline (no \"format\": \"{FORMAT}\")")
    if type(doc.get("version")) is not int or doc.get("version") != VERSION:
        raise ExperimentError(f"{path}: baseline format version {doc.get('version')!r}; this "
                              f"quadhil reads version {VERSION}")
    proto = protocol_sha256()
    if doc.get("protocol_sha256") != proto:
        raise ExperimentError(f"{path}: made with another protocol.toml (sha256 "
                              f"{str(doc.get('protocol_sha256'))[:12]}, now {proto[:12]}); "
                              "make the baseline again")
    scenarios = doc.get("scenarios")
    if not isinstance(scenarios, dict) or not scenarios:
        raise ExperimentError(f"{path}: no scenarios")
    for name, s in scenarios.items():
        if name not in NAMES:
            raise ExperimentError(f"{path}: unknown scenario {name!r}; expected one of "
                                  f"{', '.join(NAMES)}")
        ms = s.get("metrics") if isinstance(s, dict) else None
        if not isinstance(ms, dict):
            raise ExperimentError(f"{path}: {name}: no metrics")
        missing = [k for k in metric_names(name) if k not in ms]
        if missing:     # an empty or partial baseline would pass every check it lacks
            raise ExperimentError(f"{path}: {name}: incomplete, no {', '.join(missing)}")
        for k, m in ms.items():
            if k not in metric_names(name):
                raise ExperimentError(f"{path}: {name}: unknown metric {k!r}; expected one of "
                                      f"{', '.join(metric_names(name))}")
            if not isinstance(m, dict) or not (m.get("value") is None or _number(m["value"])) \
                    or not _number(m.get("tolerance")) or m["tolerance"] < 0:
                raise ExperimentError(f"{path}: {name}.{k}: expected {{\"value\": number or "
                                      "null, \"tolerance\": number >= 0}")
    return doc


@dataclass(frozen=True)
class Row:
    scenario: str
    metric: str
    baseline: float | None
    now: float | None
    tolerance: float

    @property
    def limit(self) -> float | None:
        """The worst value that still passes (a magnitude for BY_MAGNITUDE); None when the
        baseline's is None (never settled or rose): every value passes, and improves on it."""
        from quadhil.analysis import metrics
        return None if self.baseline is None else \
            metrics.judged(self.metric, self.baseline) + self.tolerance

    @property
    def change(self) -> str:
        """"ok", "improved" or "regressed": one-sided (metrics.change), lower is better."""
        from quadhil.analysis import metrics
        return metrics.change(self.metric, self.baseline, self.now, self.tolerance)

    @property
    def ok(self) -> bool:
        return self.change != "regressed"


@dataclass(frozen=True)
class Verdict:
    scenario: str
    status: str             # one of STATUSES
    rows: tuple[Row, ...]
    log: Path
    plot: Path | None = None
    now: Flown | None = None
    base: Flown | None = None

    @property
    def regressed(self) -> tuple[Row, ...]:
        return tuple(r for r in self.rows if r.change == "regressed")

    @property
    def improved(self) -> tuple[Row, ...]:
        return tuple(r for r in self.rows if r.change == "improved")


def status(bit_identical: bool, rows: tuple[Row, ...]) -> str:
    changes = {r.change for r in rows}
    return BIT_IDENTICAL if bit_identical else REGRESSED if "regressed" in changes else \
        IMPROVED if "improved" in changes else WITHIN


def check(doc: dict, elf: Path, board, out: Path, executor=None) -> list[Verdict]:
    """Re-fly every scenario of a loaded baseline; a verdict per scenario, with an overlay plot
    (now, desired, the baseline's trace) in `out` for each regressed one."""
    names = list(doc["scenarios"])
    flights = fly_all(names, elf, board, out, executor)
    verdicts = []
    for n, f in flights.items():
        base = doc["scenarios"][n]
        now = figures(f, n)
        rows = tuple(Row(n, k, m["value"], now[k], m["tolerance"])
                     for k, m in base["metrics"].items())
        judged = status(f.sha256 == base.get("log_sha256"), rows)
        plot = _plot(f, n, base.get("trace"), out) if judged == REGRESSED else None
        verdicts.append(Verdict(n, judged, rows, f.log, plot, Flown.of(f),
                                Flown.of_baseline(doc)))
    return verdicts


def _plot(flight: api.Flight, name: str, trace: dict | None, out: Path) -> Path:
    from quadhil.analysis.plot import plot_log
    png = out / f"{name}-regressed.png"
    if name == HOVER:
        return plot_log(flight.log, ["x_m", "y_m", "z_m"], png)
    reference = None
    if isinstance(trace, dict) and len(trace) == 2:
        reference = out / f"{name}-baseline.csv"
        cols = list(trace)
        rows = zip(*(trace[c] for c in cols))
        reference.write_text(",".join(cols) + "\n" + "".join(f"{t!r},{y!r}\n" for t, y in rows))
    return flight.plot(png, name, reference)
