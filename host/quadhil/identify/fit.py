"""The fit: scipy least_squares on the replay's state errors, the parameters scaled by their
start values, with bounds and a robust loss; then what the log says about each parameter.

Two passes: the first weighs the state components by fixed scales (replay.SCALES), the second,
from the first's optimum, by each component's own residual RMS there (so a noisy channel counts
less, as in a maximum-likelihood fit), with the soft-L1 loss that discounts outlying rows.

Uncertainty comes from the Jacobian at the optimum: covariance s^2 (J^T J)^-1 in the
singular-value basis, or where larger the sandwich estimate clustered by segment (a segment's
errors are correlated with each other). A direction whose singular value is below FLAT_RATIO of the largest is
flat - the log does not constrain it - and a parameter that loads on it gets an infinite
interval; a parameter whose 95 % half-width exceeds REL_LIMIT of its estimate is not determined
either. Both are reported as not identifiable, never silently returned. The intervals cover
noise, not bias: in a closed loop the inputs answer the process noise, which biases an
output-error fit (docs/identify.md)."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from quadhil.identify.replay import DRAG, Replay

FLAT_RATIO = 1e-9       # singular value / largest: below, numerically null
FLAT_SIGMA = 1.0        # a direction whose relative std exceeds this is flat
FLAT_LOADING = 0.1      # a parameter is in a flat direction when it loads more than this on it
REL_LIMIT = 0.5         # 95 % half-width / |estimate| above which a parameter is not determined
Z95 = 1.959964
BOUNDS = (1e-2, 1e2)    # relative to the start value (drag may also go to zero)
CHANNEL_FLOOR = 1e-7    # the smallest residual RMS a channel is weighted by (the log's digits)
PENALTY = 1e3           # the residual of a candidate the dynamics refuse
DIFF_STEP = 1e-6        # relative step of the finite-difference Jacobian


@dataclass
class Estimate:
    name: str
    start: float
    value: float
    sigma: float            # inf when the log does not constrain it
    identifiable: bool
    reason: str | None = None

    @property
    def ci95(self) -> tuple[float, float]:
        return (self.value - Z95 * self.sigma, self.value + Z95 * self.sigma)

    def as_dict(self) -> dict:
        lo, hi = self.ci95
        finite = np.isfinite(self.sigma)
        return {"value": self.value, "start": self.start,
                "ci95": [lo, hi] if finite else None, "sigma": self.sigma if finite else None,
                "identifiable": self.identifiable, "reason": self.reason}


@dataclass
class FitResult:
    estimates: list[Estimate]
    correlation: np.ndarray         # (n, n); nan where a parameter is unconstrained
    flat: list[dict]                # flat directions: ratio and the loadings that matter
    rms_before: np.ndarray          # (12,) state error RMS of the replay at the start values
    rms_after: np.ndarray
    nfev: int
    wall_s: float
    segments: int
    kind: str
    message: str
    warnings: list[str] = field(default_factory=list)

    @property
    def values(self) -> dict[str, float]:
        return {e.name: e.value for e in self.estimates}

    @property
    def names(self) -> list[str]:
        return [e.name for e in self.estimates]


def identify(replay: Replay, names: list[str], start: dict[str, float],
             loss: str = "soft_l1", f_scale: float = 3.0) -> FitResult:
    """Fit `names` (replay.PARAMS) starting from start[name] > 0; every other parameter stays
    at its start value."""
    t0 = time.perf_counter()
    p0 = np.array([start[n] for n in names])
    lower = np.array([0.0 if n in DRAG else BOUNDS[0] for n in names])
    upper = np.full(len(names), BOUNDS[1])

    def values(theta):
        return {**start, **dict(zip(names, theta * p0))}

    size = replay.residuals(start).size

    def fun(theta):
        try:
            return replay.residuals(values(theta))
        except ValueError:      # not physical (inertias off the triangle): a step to refuse
            return np.full(size, PENALTY)

    def jac(theta):
        """Forward differences, backward where the forward step is not physical (an inertia
        at the triangle inequality), so the Jacobian never sees the penalty."""
        f0 = replay.residuals(values(theta))
        out = np.empty((f0.size, len(theta)))
        for j in range(len(theta)):
            h = DIFF_STEP * max(1.0, abs(theta[j]))
            for step in (h, -h):
                x = theta.copy()
                x[j] += step
                if not lower[j] <= x[j] <= upper[j]:
                    continue
                try:
                    out[:, j] = (replay.residuals(values(x)) - f0) / step
                    break
                except ValueError:
                    continue
            else:
                out[:, j] = 0.0
        return out

    kw = dict(bounds=(lower, upper), jac=jac, x_scale="jac", method="trf")
    rms_before = _rms(replay.errors(values(np.ones(len(names)))))
    first = least_squares(fun, np.ones(len(names)), **kw)
    replay.weights = 1.0 / np.maximum(_rms(replay.errors(values(first.x))), CHANNEL_FLOOR)
    res = least_squares(fun, first.x, loss=loss, f_scale=f_scale, **kw)
    est, corr, flat = _uncertainty(res, names, p0, np.repeat(replay.segment_ids, 12))
    starts = dict(zip(names, p0))
    estimates = [Estimate(n, starts[n], *est[n]) for n in names]
    warnings = [f"{e.name} is not identifiable from this log ({e.reason}); it keeps a value "
                "the log does not support" for e in estimates if not e.identifiable]
    warnings += [f"{e.name} ended at its bound ({e.value:.4g})" for e in estimates
                 if e.identifiable and (e.value <= lower[names.index(e.name)] * e.start * 1.0001
                                        or e.value >= upper[names.index(e.name)] * e.start
                                        * 0.9999)]
    return FitResult(estimates, corr, flat, rms_before, _rms(replay.errors(values(res.x))),
                     first.nfev + res.nfev, time.perf_counter() - t0, replay.segments,
                     replay.kind, res.message, warnings)


def _clustered(bread: np.ndarray, jac: np.ndarray, fun: np.ndarray,
               groups: np.ndarray) -> np.ndarray:
    """The sandwich covariance with the segments as clusters: a segment's errors grow from one
    start, so they are correlated with each other and not with another segment's."""
    ids, inverse = np.unique(groups, return_inverse=True)
    scores = np.zeros((len(ids), jac.shape[1]))
    np.add.at(scores, inverse, jac * fun[:, None])
    meat = scores.T @ scores * len(ids) / max(1, len(ids) - 1)
    return bread @ meat @ bread


def _rms(errors: np.ndarray) -> np.ndarray:
    return np.sqrt(np.mean(errors ** 2, axis=0))


def _uncertainty(res, names: list[str], p0: np.ndarray, groups: np.ndarray):
    """Per parameter (value, sigma, identifiable, reason), the correlation matrix and the flat
    directions, from the (loss-modified) Jacobian at the optimum. groups[i]: the segment of
    residual i, the cluster of the robust covariance."""
    n = len(names)
    m = res.fun.size
    s2 = 2.0 * res.cost / max(1, m - n)
    _, sv, vt = np.linalg.svd(res.jac, full_matrices=False)
    flat_dirs = [i for i in range(n) if sv[i] <= FLAT_RATIO * sv[0]
                 or np.sqrt(s2) > FLAT_SIGMA * sv[i]]
    good = [i for i in range(n) if i not in flat_dirs]
    v = vt.T
    bread = (v[:, good] / sv[good] ** 2) @ v[:, good].T
    cov = bread * s2                                            # relative units
    robust = _clustered(bread, res.jac, res.fun, groups)
    sd_robust = np.sqrt(np.clip(np.diag(robust), 0, None))
    unconstrained = set()
    flat = []
    for i in flat_dirs:
        load = {names[j]: float(v[j, i]) for j in range(n) if abs(v[j, i]) > FLAT_LOADING}
        unconstrained |= set(load)
        flat.append({"ratio": float(sv[i] / sv[0]) if sv[0] > 0 else 0.0, "loadings": load})
    value = res.x * p0
    sigma = np.maximum(np.sqrt(np.clip(np.diag(cov), 0, None)), sd_robust) * p0
    out = {}
    for j, name in enumerate(names):
        if name in unconstrained:
            out[name] = (float(value[j]), float("inf"), False, "flat direction: the log does "
                         "not change with it")
            sigma[j] = np.inf
        elif Z95 * sigma[j] > REL_LIMIT * abs(value[j]):
            out[name] = (float(value[j]), float(sigma[j]), False,
                         f"95 % interval +-{100 * Z95 * sigma[j] / abs(value[j]):.0f} %")
        else:
            out[name] = (float(value[j]), float(sigma[j]), True, None)
    sd = np.sqrt(np.clip(np.diag(cov), 0, None))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(sd, sd)
    for j, name in enumerate(names):
        if name in unconstrained:
            corr[j, :] = corr[:, j] = np.nan
    return out, corr, flat
