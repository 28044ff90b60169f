"""Campaign specifications: which scenario, how many runs, and the distributions of its parameters.

A spec is a TOML file (paths relative to it):

    name = "wind_robustness"
    scenario = "../build/scenarios/paper_wind.ssp"
    runs = 20
    seed = 2026                # run k draws its parameters from numpy's default_rng([seed, k])
    stop_time = 40.0           # optional [s]
    settle_time = 30.0         # optional [s]: start of the window of the settled metrics

    [parameters]               # "component.parameter" = a distribution
    "wind.intensity" = { distribution = "uniform", low = 0.0, high = 0.3 }
    "plant.balloon.drag_coefficient" = { distribution = "normal", mean = 0.5, std = 0.05 }
    "plant.payload.mass" = { distribution = "lognormal", mean = 0.0, sigma = 0.05 }  # of log(value)
    "mpc.controller.kind" = { distribution = "choice", values = ["ltv", "nmpc"] }
    "wind.mean_y" = { distribution = "sequence", values = [0.0, 0.2, 0.4] }  # run k: values[k % 3]
    "wind.seed" = { distribution = "seed" }                               # an integer in [0, 2^31)
    "plant.tether.length" = { value = 4.0 }                               # the same in every run

    [metrics]                  # optional: result columns the metrics read (defaults: the paper scenarios')
    payload = "plant.payload"  # payload.x/y/z columns are "<payload>.x" ...
    reference = "mpc.ref"
    swing_rates = ["plant.payload.dphi", "plant.payload.dtheta"]
    tensions = ["plant.tether1.tension", "plant.tether2.tension", "plant.tether3.tension"]
    solve_time = "mpc.solve_time"

Every problem of a spec is reported at once (CampaignSpecError).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ScenarioError

DISTRIBUTIONS = {
    "uniform": ("low", "high"),
    "normal": ("mean", "std"),
    "lognormal": ("mean", "sigma"),
    "choice": ("values",),
    "sequence": ("values",),
    "seed": (),
    "constant": ("value",),
}
TOP_KEYS = {"name", "scenario", "runs", "seed", "stop_time", "settle_time", "parameters", "metrics"}
METRIC_KEYS = {"payload", "reference", "swing_rates", "tensions", "solve_time"}


class CampaignSpecError(ScenarioError):
    """A campaign spec is invalid; the message lists every problem, one per line."""

    def __init__(self, path: Path, problems: list[str]):
        self.problems = problems
        super().__init__(f"{path}: " + "; ".join(problems))


@dataclass(frozen=True)
class Distribution:
    """One parameter's law: ``kind`` in DISTRIBUTIONS with its arguments."""

    kind: str
    arguments: dict[str, Any]

    def sample(self, rng: np.random.Generator, run: int) -> Any:
        a = self.arguments
        if self.kind == "uniform":
            return float(rng.uniform(a["low"], a["high"]))
        if self.kind == "normal":
            return float(rng.normal(a["mean"], a["std"]))
        if self.kind == "lognormal":
            return float(rng.lognormal(a["mean"], a["sigma"]))
        if self.kind == "choice":
            return _plain(a["values"][int(rng.integers(len(a["values"])))])
        if self.kind == "sequence":
            return _plain(a["values"][run % len(a["values"])])
        if self.kind == "seed":
            return int(rng.integers(0, 2**31))
        return _plain(a["value"])


@dataclass(frozen=True)
class MetricColumns:
    payload: str = "plant.payload"
    reference: str = "mpc.ref"
    swing_rates: tuple[str, ...] = ("plant.payload.dphi", "plant.payload.dtheta")
    tensions: tuple[str, ...] = ("plant.tether1.tension", "plant.tether2.tension", "plant.tether3.tension")
    solve_time: str = "mpc.solve_time"


@dataclass(frozen=True)
class CampaignSpec:
    name: str
    scenario: Path
    runs: int
    seed: int
    parameters: dict[str, Distribution] = field(default_factory=dict)
    stop_time: float | None = None
    settle_time: float | None = None
    metrics: MetricColumns = MetricColumns()

    def draw(self, run: int) -> dict[str, Any]:
        """The parameter values of run ``run`` (the same for the same seed and run, whatever else runs)."""
        rng = np.random.default_rng([self.seed, run])
        return {name: law.sample(rng, run) for name, law in sorted(self.parameters.items())}


def load_spec(path: Path) -> CampaignSpec:
    """Read and check a spec file (CampaignSpecError lists every problem)."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise CampaignSpecError(path, ["no such file"]) from None
    except tomllib.TOMLDecodeError as error:
        raise CampaignSpecError(path, [f"malformed TOML: {error}"]) from None
    problems = [f"unknown key {k!r} (allowed: {', '.join(sorted(TOP_KEYS))})" for k in sorted(set(data) - TOP_KEYS)]
    problems += [f"missing key {k!r}" for k in ("scenario", "runs") if k not in data]
    runs, seed = data.get("runs", 1), data.get("seed", 0)
    if not _is_int(runs) or runs < 1:
        problems.append(f"runs = {runs!r}: must be an integer >= 1")
    if not _is_int(seed) or seed < 0:
        problems.append(f"seed = {seed!r}: must be an integer >= 0")
    for key in ("stop_time", "settle_time"):
        if key in data and not (_is_number(data[key]) and data[key] >= 0):
            problems.append(f"{key} = {data[key]!r}: must be a number >= 0 [s]")
    parameters = {}
    for name, raw in (data.get("parameters") or {}).items():
        law, law_problems = _distribution(name, raw)
        problems += law_problems
        if law is not None:
            parameters[name] = law
    metrics, metric_problems = _metrics(data.get("metrics") or {})
    problems += metric_problems
    scenario = (path.parent / str(data.get("scenario", ""))).resolve()
    if "scenario" in data and not scenario.exists():
        problems.append(f"scenario = {data['scenario']!r}: {scenario} does not exist (run `cosim build`?)")
    if problems:
        raise CampaignSpecError(path, problems)
    return CampaignSpec(str(data.get("name", path.stem)), scenario, runs, seed, parameters,
                        data.get("stop_time"), data.get("settle_time"), metrics)


def _distribution(name: str, raw: Any) -> tuple[Distribution | None, list[str]]:
    where = f"parameters.{name!r}"
    if "." not in name:
        return None, [f"{where}: must be 'component.parameter'"]
    if not isinstance(raw, dict):
        return None, [f"{where} = {raw!r}: must be a table such as {{ distribution = \"uniform\", low = 0, high = 1 }}"]
    raw = dict(raw)
    kind = raw.pop("distribution", "constant" if "value" in raw else None)
    if kind not in DISTRIBUTIONS:
        return None, [f"{where}: distribution {kind!r}: allowed: {', '.join(DISTRIBUTIONS)}"]
    expected = DISTRIBUTIONS[kind]
    problems = [f"{where}: {kind} needs {k!r}" for k in expected if k not in raw]
    problems += [f"{where}: {kind} takes no {k!r} (it takes: {', '.join(expected) or 'nothing'})"
                 for k in sorted(set(raw) - set(expected))]
    if problems:
        return None, problems
    if kind in ("choice", "sequence") and not (isinstance(raw["values"], list) and raw["values"]):
        problems.append(f"{where}: values = {raw['values']!r}: must be a non-empty list")
    for key in ("low", "high", "mean", "std", "sigma"):
        if key in raw and not _is_number(raw[key]):
            problems.append(f"{where}: {key} = {raw[key]!r}: must be a finite number")
    if not problems and kind == "uniform" and not raw["low"] <= raw["high"]:
        problems.append(f"{where}: low = {raw['low']!r} > high = {raw['high']!r}")
    if not problems and kind in ("normal", "lognormal") and raw.get("std", raw.get("sigma")) < 0:
        problems.append(f"{where}: the spread must be >= 0")
    return (None if problems else Distribution(kind, raw)), problems


def _metrics(raw: dict) -> tuple[MetricColumns, list[str]]:
    problems = [f"metrics: unknown key {k!r} (allowed: {', '.join(sorted(METRIC_KEYS))})" for k in sorted(set(raw) - METRIC_KEYS)]
    values = {k: (tuple(v) if isinstance(v, list) else v) for k, v in raw.items() if k in METRIC_KEYS}
    return MetricColumns(**values), problems


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _plain(value: Any) -> Any:
    """numpy scalars as Python values (FMI setters and JSON want them)."""
    return value.item() if isinstance(value, np.generic) else value
