"""What an application registers with the engine: commands, figures, metrics, presets, a hardware bridge.

The engine (this package) runs any FMI 2.0 co-simulation; it knows no model.
An application built on it describes itself with one ``Application`` and hands
it to ``orchestrator.cli.main``:

    APP = Application(prog="mytool", description="...",
                      library=ModelLibrary(presets={"fast": fast_values}, fmu_folders=(build / "fmus",)),
                      commands=(Command("build", "build the FMUs", add_build_options, run_build),),
                      metric_sets=(MY_METRICS,), plotter=my_figures)
    raise SystemExit(orchestrator.cli.main(None, APP))

Everything here is plain data and module-level functions, so it pickles to the
worker processes of a campaign.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import ScenarioError
from .verdict import Judge, no_judge


@dataclass(frozen=True)
class Command:
    """A subcommand: its name, one line of help, how it adds its options, and what it does (exit code)."""

    name: str
    help: str
    configure: Callable[[argparse.ArgumentParser], None]
    execute: Callable[[argparse.Namespace], int]
    #: Takes its own argv (``cosim NAME ...`` passed through untouched) instead of configure/execute.
    passthrough: Callable[[list[str]], int] | None = None


@dataclass(frozen=True)
class RunProduct:
    """Something an application makes from a completed run's folder, asked for with a ``run`` flag.

    ``flag`` (e.g. "--animate") is added to ``run``; ``make(results_folder)`` returns the files it wrote.
    """

    flag: str
    help: str
    make: Callable[[Path], list[Path]]


@dataclass(frozen=True)
class HardwareBridge:
    """An FMU that stands in for a component of another FMU, talking to hardware (``--hil COMPONENT=PORT``).

    ``replaces``: FMU file names it may replace (it has their variables); ``port_parameter``: its
    String parameter that receives PORT.
    """

    fmu: str
    replaces: tuple[str, ...]
    port_parameter: str = "port"


#: generate(table, counts, where) -> {component name: TOML component table} (ModelLibrary.component_generators)
ComponentGenerator = Callable[[Any, Mapping[str, int], str], dict[str, dict]]
#: provide(file name, counts, folders) -> the FMU file to use, or None (ModelLibrary.fmu_provider)
FmuProvider = Callable[[str, Mapping[str, int], tuple[Path, ...]], Path | None]


@dataclass(frozen=True)
class ModelLibrary:
    """What an application offers the scenarios it runs.

    presets: name -> function returning shared-parameter values (``preset = "NAME"`` in a scenario);
    fmu_folders: where FMU files a scenario names are looked for after its own folder;
    scenario_folders: where scenarios given by name (``cosim run NAME``) are found, as NAME.ssp;
    source_folders: where a TOML scenario's ``extends = "NAME"`` finds NAME.toml after the file's own folder;
    hardware: the bridge ``--hil`` uses, if any;
    judge: whether a finished run did its task (orchestrator.verdict; default: always);
    task_criteria: the names a scenario's [task] table may use (the judge's; others are refused);
    paced_parameters: parameter values set in a run paced against the wall clock (``--real-time``, ``--hil``) on
    every component whose FMU declares a parameter of that name, unless the run or the scenario sets it
    (e.g. a controller's computation taking its measured time);
    sample_parameters: parameter names that are a sample period [s]: a component whose FMU declares one must
    have a communication step that divides its value (checked before time 0; the FMU refuses the step anyway);
    component_generators: top-level TOML tables the application turns into components (a formation of
    vehicles from a few numbers): NAME -> generate(table, counts, where) returning {component name: {"fmu":
    ..., "parameters": {...}}}, merged under the scenario's own [components] (which may override them);
    fmu_provider: the application's choice of FMU file for a name a TOML scenario gives, for the scenario's
    counts (e.g. a build for N vehicles, made on first use): provide(file name, counts, folders searched)
    returns its path, or None to let the engine look in the folders; it raises ScenarioError for an FMU it
    cannot provide;
    missing_fmu_hint: what the user does about an FMU file that is not found (e.g. "run `mytool build`").
    """

    presets: Mapping[str, Callable[[], Mapping[str, Any]]] = field(default_factory=dict)
    fmu_folders: tuple[Path, ...] = ()
    scenario_folders: tuple[Path, ...] = ()
    source_folders: tuple[Path, ...] = ()
    hardware: HardwareBridge | None = None
    judge: Judge = no_judge
    task_criteria: tuple[str, ...] = ()
    paced_parameters: Mapping[str, Any] = field(default_factory=dict)
    sample_parameters: tuple[str, ...] = ()
    component_generators: Mapping[str, ComponentGenerator] = field(default_factory=dict)
    fmu_provider: FmuProvider | None = None
    missing_fmu_hint: str = "build it first"

    def preset(self, name: str, where: str) -> dict[str, Any]:
        """The values of preset ``name`` (ScenarioError naming the known ones)."""
        if name not in self.presets:
            known = ", ".join(sorted(self.presets)) or "none: this application registers no presets"
            raise ScenarioError(f"{where}: preset = {name!r}: unknown (known presets: {known})")
        return dict(self.presets[name]())


@dataclass(frozen=True)
class MetricSet:
    """Metrics of one run, computed from its results (a campaign's table has a column per metric).

    ``compute(results, options, settle_time)`` gets results.csv as {column: array}, the spec's
    ``[metrics]`` options merged over ``options`` (the allowed keys and their defaults) and the
    start of the settled window [s] (None: the metric set's choice); it returns {metric: value},
    NaN where the results lack a column. ``headline`` is the metric the summary plot draws,
    ``headline_label`` its axis label with unit.
    """

    name: str
    compute: Callable[[Mapping[str, Any], Mapping[str, Any], float | None], dict[str, Any]]
    metrics: tuple[str, ...]
    options: Mapping[str, Any] = field(default_factory=dict)
    headline: str | None = None
    headline_label: str = ""


def no_metrics(results: Mapping[str, Any], options: Mapping[str, Any], settle_time: float | None) -> dict[str, Any]:
    """The engine's own metric set computes nothing: a campaign row then holds parameters and status."""
    return {}


#: The metric set of a campaign when neither its spec nor the application names one.
NO_METRICS = MetricSet("none", no_metrics, ())


@dataclass(frozen=True)
class Application:
    """An application on the engine: the command's name, its extra commands and what they plug in.

    plotter(results_folder, out_folder_or_None) -> written PNG paths, for ``plot`` and ``run --plot``
    (None: the engine's generic time plots). ``default_metric_set``: the metric set a campaign spec
    gets when it names none. ``distribution``: the installed package whose version metadata.json records.
    """

    prog: str = "cosim"
    description: str = "FMI 2.0 co-simulation master"
    library: ModelLibrary = field(default_factory=ModelLibrary)
    commands: tuple[Command, ...] = ()
    plotter: Callable[[Path, Path | None], list[Path]] | None = None
    run_products: tuple[RunProduct, ...] = ()
    live_page: Callable[[], Any] | None = None  # gives the orchestrator.live.LivePage of `run --live`, called only
    #                                             when a run serves one (None: a table of every value)
    metric_sets: tuple[MetricSet, ...] = ()
    default_metric_set: str = NO_METRICS.name
    distribution: str | None = None

    def metric_set(self, name: str | None, where: str) -> MetricSet:
        """The registered metric set ``name`` (None: the default), ScenarioError naming the known ones."""
        known = {m.name: m for m in (NO_METRICS, *self.metric_sets)}
        chosen = self.default_metric_set if name is None else name
        if chosen not in known:
            raise ScenarioError(f"{where}: metric set {chosen!r}: unknown (known: {', '.join(sorted(known))})")
        return known[chosen]


#: The engine alone: no application commands, no presets, no hardware bridge.
ENGINE = Application()
