"""Plant parameters of an experiment: their names and default values, the checks of a value,
and the sweep specification NAME[+NAME]=V1,V2,..."""

from __future__ import annotations

import math
from dataclasses import dataclass

from quadhil.experiments.errors import ExperimentError
from quadhil.vehicle.params import PARAM_AXIS as PARAM_AXIS  # the sweeps' axis per parameter
from quadhil.vehicle.params import PARAM_PATHS


def plant_defaults() -> dict[str, float]:
    """The dynamics core's default value of every PARAM_PATHS parameter."""
    from quadhil import _dynamics        # loaded where a value is needed, not by the CLI parser
    body = _dynamics.PlantParams().body
    out = {}
    for name, (attr, i) in PARAM_PATHS.items():
        v = getattr(body, attr)
        out[name] = float(v if i is None else v[i])
    return out


def check_param_name(name: str, what: str = "parameter") -> str:
    if name not in PARAM_PATHS:
        raise ExperimentError(f"unknown plant {what} {name!r}; valid names: "
                              f"{', '.join(PARAM_PATHS)}")
    return name


def check_value(name: str, value: float, where: str) -> None:
    """Physical range of a plant parameter: drag >= 0, mass and inertias > 0."""
    if not math.isfinite(value):
        raise ExperimentError(f"{where}: {value!r} is not a finite number")
    if name.startswith(("k", "c")) and value < 0:
        raise ExperimentError(f"{where}: drag coefficient {name} must be >= 0, got {value:g}")
    if name in ("mass", "ixx", "iyy", "izz") and value <= 0:
        raise ExperimentError(f"{where}: {name} must be > 0, got {value:g}")


@dataclass(frozen=True)
class SweepSpec:
    """names: one parameter, or several tied to the same value (kx+ky: the paper applied kx to
    both x and y); values in the order given."""
    names: tuple[str, ...]
    values: tuple[float, ...]
    texts: tuple[str, ...]          # the values as typed, for messages

    @property
    def label(self) -> str:
        return "+".join(self.names)

    def overrides(self, value: float) -> dict[str, float]:
        return {n: value for n in self.names}


def parse_sweep_spec(text: str) -> SweepSpec:
    """'kx=0.65,1,1.25' or 'kx+ky=0.65,1'. Errors name the parameter and the item."""
    name_part, sep, values_part = text.partition("=")
    if not sep or not name_part.strip():
        raise ExperimentError(f"sweep: expected NAME=V1,V2,... (e.g. kx=0.65,1,1.25), "
                              f"got {text!r}")
    names = _spec_names(name_part)
    label = "+".join(names)
    items = values_part.split(",")
    if not values_part.strip():
        raise ExperimentError(f"sweep {label}: no values after '='")
    values, texts, seen = [], [], {}
    for i, item in enumerate(items, 1):
        where = f"sweep {label}: item {i} of {len(items)}"
        s = item.strip()
        v = _spec_value(names, s, where)
        if v in seen:
            raise ExperimentError(f"sweep {label}: value {s} appears twice (items {seen[v]} "
                                  f"and {i})")
        seen[v] = i
        values.append(v)
        texts.append(s)
    return SweepSpec(names, tuple(values), tuple(texts))


def _spec_names(name_part: str) -> tuple[str, ...]:
    names = tuple(n.strip() for n in name_part.split("+"))
    for n in names:
        if not n:
            raise ExperimentError(f"sweep: empty parameter name in {name_part!r}")
        check_param_name(n)
    if len(set(names)) != len(names):
        raise ExperimentError(f"sweep: parameter named twice in {name_part!r}")
    return names


def _spec_value(names: tuple[str, ...], s: str, where: str) -> float:
    if not s:
        raise ExperimentError(f"{where} is empty")
    try:
        v = float(s)
    except ValueError:
        raise ExperimentError(f"{where}, {s!r}, is not a number") from None
    for n in names:
        check_value(n, v, f"{where}, {s!r}")
    return v


def parse_param_overrides(pairs: dict[str, float], what: str = "--param") -> dict[str, float]:
    out = {}
    for name, value in pairs.items():
        check_param_name(name)
        check_value(name, float(value), f"{what} {name}")
        out[name] = float(value)
    return out


def fmt_value(v: float) -> str:
    return format(v, "g")
