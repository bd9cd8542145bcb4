"""What a tuning candidate is flown on: one Flight (a named step with its plant and disturbances)
for a nominal tuning, or the fixed, seeded variation set of a robust one, whose worst case is the
candidate's cost.

The set is small on purpose (every candidate flies all of it) and sits at the corners of what the
bench does not know about a real vehicle: the drag fits (the paper's kx fits span 0.65..2 N s/m
around the 1.25 default), the payload, gusts and load-cell noise."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from quadhil.experiments.params import plant_defaults
from quadhil.scenario import Scenario

# Worst case, not mean + k * spread: with five runs per candidate a spread is a poor estimate,
# and "no variation is worse than this" is the claim an engineer can check by flying them.
AGGREGATE = "max"
DRAG = ("kx", "ky", "kz", "cx", "cy", "cz")
MASS = ("mass", "ixx", "iyy", "izz")


@dataclass(frozen=True)
class Variation:
    name: str
    about: str
    drag: float = 1.0               # every drag coefficient times this
    mass: float = 1.0               # mass and the three inertias times this
    gust_std: float = 0.0           # N, added (in quadrature) to the run's gusts
    loadcell_noise: float = 0.0     # N and N m, added (in quadrature) to the run's noise


VARIATIONS = (
    Variation("nominal", "the plant and disturbances as given"),
    Variation("light-low-drag", "mass and inertia -10 %, every drag coefficient x0.52 "
              "(kx 1.25 -> 0.65 N s/m)", drag=0.52, mass=0.9),
    Variation("heavy-high-drag", "mass and inertia +10 %, every drag coefficient x1.6 "
              "(kx 1.25 -> 2.0 N s/m)", drag=1.6, mass=1.1),
    # The disturbance levels of the closed-loop acceptance test.
    Variation("gusts", "gusts of 0.3 N std per axis (tau 1 s)", gust_std=0.3),
    Variation("load-cell-noise", "load-cell noise of 0.05 N / N m std per channel",
              loadcell_noise=0.05),
)


def describe_variations() -> str:
    """The set as --help and tune.json state it."""
    return "; ".join(f"{v.name}: {v.about}" for v in VARIATIONS)


@dataclass(frozen=True)
class Flight:
    """One run every candidate flies: the step on `axis` with this plant and these
    disturbances (seeded alike for every candidate, so candidates meet the same gusts)."""
    name: str                       # the axis, or axis:variation
    axis: str
    scenario: Scenario
    plant: dict
    about: str = "nominal"
    judge: object = None            # its own judge (a margin probe's), else the stage's

    @property
    def file_name(self) -> str:
        return self.name.replace(":", "-")

    def to_dict(self) -> dict:
        d = self.scenario.disturbances
        return {"name": self.name, "axis": self.axis, "about": self.about,
                "plant": dict(self.plant), "gust_std_N": d.gust_std,
                "loadcell_noise_N_Nm": d.loadcell_noise, "seed": self.scenario.seed}


def flights(axis: str, scenario: Scenario, fixed: dict, robust: bool) -> tuple[Flight, ...]:
    """The nominal flight, or one per variation (on top of --param and the disturbances)."""
    if not robust:
        return (Flight(axis, axis, scenario, dict(fixed)),)
    return tuple(_vary(axis, scenario, fixed, v) for v in VARIATIONS)


def _vary(axis: str, scenario: Scenario, fixed: dict, v: Variation) -> Flight:
    base = {**plant_defaults(), **fixed}
    plant = dict(fixed)
    for names, factor in ((DRAG, v.drag), (MASS, v.mass)):
        if factor != 1.0:
            plant.update({n: base[n] * factor for n in names})
    d = scenario.disturbances
    dist = replace(d, gust_std=math.hypot(d.gust_std, v.gust_std),
                   loadcell_noise=math.hypot(d.loadcell_noise, v.loadcell_noise))
    return Flight(f"{axis}:{v.name}", axis, scenario.with_(disturbances=dist), plant, v.about)
