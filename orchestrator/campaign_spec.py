"""Campaign specifications: which scenario, how many runs, and the distributions of its parameters.

A spec is a TOML file (paths relative to it):

    name = "robustness"
    scenario = "loop"          # a scenario file (relative to the spec), or the name of a built one
    runs = 20
    seed = 2026                # run k draws its parameters from numpy's default_rng([seed, k])
    stop_time = 40.0           # optional [s]
    settle_time = 30.0         # optional [s]: start of the window of the settled metrics

    [parameters]               # "component.parameter" (or a shared parameter's name) = a distribution
    "vehicle.mass" = { distribution = "uniform", low = 0.0, high = 0.3 }
    "vehicle.friction" = { distribution = "normal", mean = 0.5, std = 0.05 }
    "load.mass" = { distribution = "lognormal", mean = 0.0, sigma = 0.05 }  # of log(value)
    "controller.kind" = { distribution = "choice", values = ["a", "b"] }
    "disturbance.mean" = { distribution = "sequence", values = [0.0, 0.2, 0.4] }  # run k: values[k % 3]
    "disturbance.seed" = { distribution = "seed" }                        # an integer in [0, 2^31)
    "vehicle.length" = { value = 4.0 }                                     # the same in every run

    [metrics]                  # optional: set = a metric set the application registers (default: its
    set = "tracking"           # default one), and that set's options (orchestrator.application.MetricSet)

Every problem of a spec is reported at once (CampaignSpecError).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .application import ENGINE, NO_METRICS, Application, MetricSet
from .errors import ScenarioError
from .run import find_scenario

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
        """The value of run ``run`` from ``rng`` (or from the run number, for sequence)."""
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
class CampaignSpec:
    """A checked campaign spec (orchestrator.campaign_spec module docstring)."""
    name: str
    scenario: Path
    runs: int
    seed: int
    parameters: dict[str, Distribution] = field(default_factory=dict)
    stop_time: float | None = None
    settle_time: float | None = None
    metrics: MetricSet = NO_METRICS
    metric_options: dict[str, Any] = field(default_factory=dict)  # the metric set's options, defaults filled in

    def draw(self, run: int) -> dict[str, Any]:
        """The parameter values of run ``run`` (the same for the same seed and run, whatever else runs)."""
        rng = np.random.default_rng([self.seed, run])
        return {name: law.sample(rng, run) for name, law in sorted(self.parameters.items())}


def load_spec(path: Path, application: Application = ENGINE) -> CampaignSpec:
    """Read and check a spec file (CampaignSpecError lists every problem); metric sets and
    scenarios by name come from ``application``."""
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
    metrics, options, metric_problems = _metrics(data.get("metrics") or {}, application)
    problems += metric_problems
    scenario, scenario_problem = _scenario(path, data.get("scenario"), application)
    problems += scenario_problem
    if problems:
        raise CampaignSpecError(path, problems)
    return CampaignSpec(str(data.get("name", path.stem)), scenario, runs, seed, parameters,
                        data.get("stop_time"), data.get("settle_time"), metrics, options)


def _scenario(path: Path, given: Any, application: Application) -> tuple[Path, list[str]]:
    """The scenario file: relative to the spec, else a built scenario of that name."""
    if given is None:
        return Path(), []
    relative = (path.parent / str(given)).resolve()
    if relative.exists():
        return relative, []
    try:
        found = find_scenario(Path(str(given)), application.library)
    except ScenarioError as error:
        return relative, [f"scenario = {given!r}: {relative} does not exist ({error})"]
    if not found.exists():
        return relative, [f"scenario = {given!r}: {relative} does not exist (build it first?)"]
    return found.resolve(), []


def _distribution(name: str, raw: Any) -> tuple[Distribution | None, list[str]]:
    where = f"parameters.{name!r}"  # the name is checked against the scenario (campaign.check_spec_against_scenario)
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


def _metrics(raw: dict, application: Application) -> tuple[MetricSet, dict[str, Any], list[str]]:
    """The [metrics] table: the metric set it names (or the default) and its options over their defaults."""
    raw = dict(raw)
    try:
        metrics = application.metric_set(raw.pop("set", None), "metrics")
    except ScenarioError as error:
        return NO_METRICS, {}, [str(error)]
    allowed = ", ".join(sorted(metrics.options)) or "none"
    problems = [f"metrics: unknown key {k!r} for metric set {metrics.name!r} (allowed: set, {allowed})"
                for k in sorted(set(raw) - set(metrics.options))]
    options = {**metrics.options, **{k: (tuple(v) if isinstance(v, list) else v) for k, v in raw.items()}}
    return metrics, options, problems


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _plain(value: Any) -> Any:
    """numpy scalars as Python values (FMI setters and JSON want them)."""
    return value.item() if isinstance(value, np.generic) else value
