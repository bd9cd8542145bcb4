"""A loop's frequency response from a closed-loop run with a chirp in it, and the figures a
control engineer judges a tune by: bandwidth, gain and phase margin, sensitivity peak.

Two experiments, each a scenario the emulated closed loop flies (quadhil freq):
- a chirp on the loop's setpoint r: the closed-loop response T_r = Y / R, whose -3 dB point is
  the bandwidth;
- a chirp n on the measurement the board is sent (scenario.Probe: the board sees M = Y + N):
  with the loop broken there, L = -Y / M, the sensitivity S = M / N = 1 / (1 + L), and the
  margins of L. That holds whatever the controller's structure (this firmware's derivative acts
  on the measured rate, so T_r alone does not give L).

Each response is the H1 estimate against the injected signal (scipy.signal.csd over welch), so
noise uncorrelated with the chirp does not bias it, with the magnitude-squared coherence
(scipy.signal.coherence); only bins with coherence >= COHERENCE count."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

COHERENCE = 0.8             # bins below this are not trusted
LOOP_PHASE_LOW = -360.0     # a loop gain's phase is shown and judged in (-360, 0] at its low end
SEGMENT_S = 8.0             # Welch segment: 1 / 8 s = 0.125 Hz resolution


@dataclass
class Response:
    """A frequency response on Welch bins: f (Hz), the complex response h, the coherence."""
    f: np.ndarray
    h: np.ndarray
    coherence: np.ndarray

    @property
    def trusted(self) -> np.ndarray:
        return self.coherence >= COHERENCE

    def db(self) -> np.ndarray:
        return 20 * np.log10(np.abs(self.h))

    def phase_deg(self, low: float = -180.0) -> np.ndarray:
        """Unwrapped, shifted by whole turns so that the lowest trusted bin (else the lowest)
        lies in (low, low + 360]."""
        ph = np.degrees(np.unwrap(np.angle(self.h)))
        ok = np.nonzero(self.trusted)[0]
        first = ph[ok[0] if len(ok) else 0]
        return ph - 360.0 * math.ceil((first - low - 360.0) / 360.0)


def estimate(x, y, hz: float, segment_s: float = SEGMENT_S) -> Response:
    """H1 = S_xy / S_xx of y against the injected x (equal samples at hz), with the coherence,
    on Welch segments of segment_s (Hann window, half overlap); the DC bin is dropped."""
    from scipy.signal import coherence, csd, welch
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    n = min(len(x), int(round(segment_s * hz)))
    f, pxy = csd(x, y, fs=hz, nperseg=n)
    _, pxx = welch(x, fs=hz, nperseg=n)
    _, c = coherence(x, y, fs=hz, nperseg=n)
    keep = f > 0
    return Response(f[keep], pxy[keep] / pxx[keep], c[keep])


def ratio(a: Response, b: Response, sign: float = 1.0) -> Response:
    """sign * a / b on their common bins (both estimated against the same injection), trusted
    where both are."""
    return Response(a.f, sign * a.h / b.h, np.minimum(a.coherence, b.coherence))


def _crossings(f, v, level: float) -> list[float]:
    """Frequencies (log-interpolated) where v crosses `level`, in order."""
    out = []
    for i in range(len(v) - 1):
        a, b = v[i] - level, v[i + 1] - level
        if a == 0:
            out.append(float(f[i]))
        elif a * b < 0:
            w = a / (a - b)
            out.append(float(math.exp(math.log(f[i]) + w * (math.log(f[i + 1]) - math.log(f[i])))))
    return out


def _at(f, v, f0: float) -> float:
    return float(np.interp(math.log(f0), np.log(f), v))


@dataclass
class Margins:
    """Of a loop gain L: the gain crossover (|L| = 1) and the phase margin there (180 + the
    phase of L, deg); the phase crossover (phase -180 deg) and the gain margin there (-|L| in
    dB); None where L does not cross in the trusted band. The lowest gain crossover counts,
    and the lowest phase crossover above it; lower_gain_margin_db is how far the gain may drop
    (|L| in dB at the highest phase crossover below the gain crossover), None without one."""
    crossover_hz: float | None
    phase_margin_deg: float | None
    phase_crossover_hz: float | None
    gain_margin_db: float | None
    lower_gain_margin_db: float | None


def margins(loop: Response) -> Margins:
    ok = loop.trusted
    # the lowest trusted bin, where a loop with an integrator sits at -90..-270 deg, in
    # (-360, 0]
    f, db, ph = loop.f[ok], loop.db()[ok], loop.phase_deg(LOOP_PHASE_LOW)[ok]
    if len(f) < 2:
        return Margins(None, None, None, None, None)
    gc = _crossings(f, db, 0.0)
    crossings = _crossings(f, ph, -180.0)
    # A phase crossing above the gain crossover bounds how far the gain may rise; one below it
    # (|L| > 1: an unstable plant such as the pitch stand's, or a PI on an inertia) how far it
    # may drop
    pc = [x for x in crossings if not gc or x > gc[0]]
    low = [x for x in crossings if gc and x < gc[0]]
    pm = 180.0 + _at(f, ph, gc[0]) if gc else None
    gm = -_at(f, db, pc[0]) if pc else None
    lower = _at(f, db, low[-1]) if low else None
    return Margins(gc[0] if gc else None, pm, pc[0] if pc else None, gm, lower)


def bandwidth(closed: Response) -> float | None:
    """The lowest trusted frequency where the closed-loop magnitude falls through -3 dB (the
    loops hold their setpoint with integral action: 0 dB at DC); None if it never does."""
    ok = closed.trusted
    f, db = closed.f[ok], closed.db()[ok]
    if len(f) < 2:
        return None
    falling = [x for x in _crossings(f, db, -3.0) if _at(f, db, x * 1.001) < -3.0]
    return falling[0] if falling else None


def sensitivity_peak(sens: Response) -> tuple[float | None, float | None]:
    """(max |S| in dB, its frequency) over the trusted bins."""
    ok = sens.trusted
    if not ok.any():
        return None, None
    db = sens.db()[ok]
    i = int(np.argmax(db))
    return float(db[i]), float(sens.f[ok][i])


def probe_responses(t, y, n, hz: float, segment_s: float = SEGMENT_S):
    """From a probed run: t and y (the measurement the plant produced) on the log's rows, n the
    probe on the same rows. Returns (L, S, T) with M = Y + N what the board saw."""
    m = np.asarray(y) + np.asarray(n)
    s = estimate(n, m, hz, segment_s)
    t_ = estimate(n, y, hz, segment_s)
    return ratio(t_, s, -1.0), s, Response(t_.f, -t_.h, t_.coherence)


@dataclass
class Figures:
    loop: str
    bandwidth_hz: float | None
    crossover_hz: float | None
    phase_margin_deg: float | None
    phase_crossover_hz: float | None
    gain_margin_db: float | None
    lower_gain_margin_db: float | None
    sensitivity_peak_db: float | None
    sensitivity_peak_hz: float | None
    trusted_hz: tuple[float, float] | None      # the span of bins with coherence >= COHERENCE

    def to_dict(self) -> dict:
        return asdict(self)


def figures(loop_name: str, setpoint: Response | None, loop: Response,
            sens: Response) -> Figures:
    m = margins(loop)
    peak, peak_hz = sensitivity_peak(sens)
    ok = loop.f[loop.trusted]
    return Figures(loop_name, bandwidth(setpoint) if setpoint is not None else None,
                   m.crossover_hz, m.phase_margin_deg, m.phase_crossover_hz, m.gain_margin_db,
                   m.lower_gain_margin_db, peak, peak_hz,
                   (float(ok[0]), float(ok[-1])) if len(ok) else None)


def response_dict(r: Response, low: float = -180.0) -> dict:
    return {"f_hz": r.f.tolist(), "magnitude_db": r.db().tolist(),
            "phase_deg": r.phase_deg(low).tolist(), "coherence": r.coherence.tolist()}


def bode_plot(path, title: str, curves: dict[str, Response], fig: Figures,
              lows: dict[str, float] | None = None):
    """Magnitude, phase and coherence of each response on log frequency; the crossover, phase
    crossover and bandwidth marked; untrusted bins drawn faint. lows: per curve, where its phase
    starts (Response.phase_deg; a loop gain's LOOP_PHASE_LOW)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    figure, (mag, ph, coh) = plt.subplots(3, 1, sharex=True, figsize=(8, 9),
                                          gridspec_kw={"height_ratios": [3, 3, 1.4]})
    for name, r in curves.items():
        ok = r.trusted
        line, = mag.semilogx(r.f[ok], r.db()[ok], ".-", ms=3, label=name)
        mag.semilogx(r.f, r.db(), color=line.get_color(), alpha=0.2, lw=0.8)
        low = (lows or {}).get(name, -180.0)
        ph.semilogx(r.f[ok], r.phase_deg(low)[ok], ".-", ms=3, color=line.get_color())
        coh.semilogx(r.f, r.coherence, color=line.get_color(), lw=1)
    for ax_ in (mag, ph):
        ax_.grid(True, which="both", alpha=0.3)
    mag.axhline(0, color="k", lw=0.6)
    ph.axhline(-180, color="k", lw=0.6)
    coh.axhline(COHERENCE, color="k", lw=0.6, ls="--")
    marks = [(fig.crossover_hz, f"PM {fig.phase_margin_deg:.1f} deg"
              if fig.phase_margin_deg is not None else ""),
             (fig.phase_crossover_hz, f"GM {fig.gain_margin_db:.1f} dB"
              if fig.gain_margin_db is not None else ""),
             (fig.bandwidth_hz, "bandwidth")]
    for f0, text in marks:
        if f0 is not None:
            for ax_ in (mag, ph):
                ax_.axvline(f0, color="gray", ls=":", lw=1)
            mag.annotate(f"{text} {f0:.2f} Hz", (f0, mag.get_ylim()[0]), rotation=90,
                         va="bottom", ha="right", fontsize=8)
    mag.set_ylabel("magnitude (dB)")
    ph.set_ylabel("phase (deg)")
    coh.set_ylabel("coherence")
    coh.set_xlabel("frequency (Hz)")
    coh.set_ylim(0, 1.05)
    mag.legend(fontsize=8)
    mag.set_title(title)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path
