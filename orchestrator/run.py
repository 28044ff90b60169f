"""One run of a scenario into a results folder: the engine behind ``cosim run``.

Writes DIR/results.csv as the run goes and DIR/metadata.json at the end in
every case (completed, failed, interrupted), stating where the run stopped.
"""

from __future__ import annotations

import hashlib
import platform
import sys
import time
from dataclasses import dataclass, field, replace
from importlib import metadata as importlib_metadata
from pathlib import Path
from typing import Callable

from .errors import FmuCallError, ScenarioError
from .events import EventPlayer, load_events
from .master import Simulation
from .pacing import RealTimePacer
from .recording import CsvRecorder, write_json_atomically
from .scenario import Endpoint, Scenario
from .ssp import locate_ssd, read_ssd
from .timebase import ns_to_seconds, seconds_to_ns
from .toml_scenario import load_toml_scenario


@dataclass
class RunOptions:
    out: Path
    stop_time: float | None = None  # [s]; default: the scenario's stop time
    events: Path | None = None
    record: list[Endpoint] | None = None  # None: every output
    record_every: int = 1  # base steps per recorded row
    overrides: dict[str, object] = field(default_factory=dict)  # 'component.parameter' -> value
    hil: dict[str, str] = field(default_factory=dict)  # component -> serial port: replaced by UgvSerialBridge.fmu
    real_time: float | None = None  # pace at this real-time factor; default 1.0 when hil is given
    base_step: float | None = None  # [s]; default: the scenario's base step (components with their own step keep it)
    progress: Callable[[float, float, float], None] | None = None  # (t, t_end, real-time factor)


@dataclass
class RunResult:
    status: str  # 'completed', 'failed' or 'interrupted'
    stopped_at: float  # simulated time reached [s]
    wall_time: float  # [s]
    metadata: dict = field(default_factory=dict)
    error: str | None = None


def load_scenario(path: Path) -> Scenario:
    """A scenario from a .toml source, a .ssp archive, a folder with SystemStructure.ssd, or a .ssd."""
    path = Path(path)
    if path.suffix == ".toml":
        return load_toml_scenario(path)
    ssd, _temporary = locate_ssd(path)
    return read_ssd(ssd)


def with_parameters(scenario: Scenario, overrides: dict[str, object]) -> Scenario:
    """The scenario with parameter values replaced or added ('component.parameter' -> value)."""
    if not overrides:
        return scenario
    names = {c.name for c in scenario.components}
    extra: dict[str, dict[str, object]] = {}
    for key, value in overrides.items():
        component, dot, parameter = key.partition(".")
        if not dot or component not in names:
            raise ScenarioError(f"--set {key}: must be 'component.parameter' with a component of {sorted(names)}")
        extra.setdefault(component, {})[parameter] = value
    components = tuple(replace(c, parameters={**c.parameters, **extra.get(c.name, {})}) for c in scenario.components)
    return replace(scenario, components=components)


BRIDGE_FMU = "UgvSerialBridge.fmu"


def with_base_step(scenario: Scenario, step: float) -> Scenario:
    """The scenario with another base step [s]; every component's own step must stay a multiple of it."""
    if not (step > 0 and step < float("inf")):
        raise ScenarioError(f"base step {step!r} s: must be a finite number > 0")
    step_ns = seconds_to_ns(step)
    for c in scenario.components:
        if c.step_ns is not None and c.step_ns % step_ns != 0:
            raise ScenarioError(f"base step {step:g} s: component {c.name!r} steps every {ns_to_seconds(c.step_ns):g} s, "
                                "which is not a multiple of it")
    return replace(scenario, base_step_ns=step_ns)


def with_hardware(scenario: Scenario, hil: dict[str, str]) -> Scenario:
    """Replace each named Ugv component by UgvSerialBridge.fmu (found beside its FMU) on the given port."""
    if not hil:
        return scenario
    names = {c.name: c for c in scenario.components}
    components = []
    for c in scenario.components:
        if c.name in hil:
            candidates = [c.fmu.parent / BRIDGE_FMU, Path("build/fmus") / BRIDGE_FMU,
                          Path(__file__).resolve().parent.parent / "build" / "fmus" / BRIDGE_FMU]
            bridge = next((p.resolve() for p in candidates if p.exists()), None)
            if bridge is None:
                raise ScenarioError(f"--hil {c.name}: {BRIDGE_FMU} not found beside {c.fmu.name} or in build/fmus "
                                    "(run `cosim build`)")
            c = replace(c, fmu=bridge, parameters={**c.parameters, "port": hil[c.name]})
        components.append(c)
    unknown = sorted(set(hil) - set(names))
    if unknown:
        raise ScenarioError(f"--hil {unknown[0]}=...: no component {unknown[0]!r} (components: {sorted(names)})")
    return replace(scenario, components=tuple(components))


def parse_assignment(text: str) -> tuple[str, object]:
    """'mpc.controller.kind=ltv' -> ('mpc.controller.kind', 'ltv'); numbers and true/false are converted."""
    key, equals, raw = text.partition("=")
    if not equals or not key:
        raise ScenarioError(f"--set {text!r}: must read component.parameter=value")
    lowered = raw.strip().lower()
    if lowered in ("true", "false"):
        return key.strip(), lowered == "true"
    for convert in (int, float):
        try:
            return key.strip(), convert(raw)
        except ValueError:
            pass
    return key.strip(), raw


def file_checksum(path: Path) -> str:
    digest = hashlib.sha256()
    target = path / "SystemStructure.ssd" if path.is_dir() else path
    digest.update(target.read_bytes())
    return digest.hexdigest()


def _versions() -> dict[str, str]:
    result = {"python": platform.python_version()}
    for package in ("fmpy", "numpy", "balloon-cosim"):
        try:
            result[package] = importlib_metadata.version(package)
        except importlib_metadata.PackageNotFoundError:
            result[package] = "not installed"
    return result


def run(scenario_path: Path, options: RunOptions) -> RunResult:
    """Run the scenario; ScenarioError (bad input) propagates before anything runs."""
    scenario_path = Path(scenario_path)
    scenario = with_hardware(with_parameters(load_scenario(scenario_path), options.overrides), options.hil)
    if options.base_step is not None:
        scenario = with_base_step(scenario, options.base_step)
    factor = options.real_time if options.real_time is not None else (1.0 if options.hil else None)
    pacer = RealTimePacer(factor, ns_to_seconds(scenario.base_step_ns)) if factor else None
    events = load_events(options.events) if options.events else None
    end_ns = _end_time(scenario, options, events)
    sim = Simulation(scenario)
    recorder = CsvRecorder(options.out / "results.csv", options.record, options.record_every)
    meta = _base_metadata(scenario, scenario_path, options, end_ns, sim)
    started = time.perf_counter()
    status, error = "failed", None
    try:
        sim.add_observer(recorder)
        if events is not None:
            player = EventPlayer(events)
            sim.add_manipulator(player)
        sim.initialize()
        if events is not None:
            player.check(sim)
        if pacer is not None:
            pacer.start()
        while sim.time_ns < end_ns:
            sim.step()
            if pacer is not None:
                pacer.wait_for(ns_to_seconds(sim.time_ns - scenario.start_ns))
            if options.progress is not None:
                wall = time.perf_counter() - started
                simulated = ns_to_seconds(sim.time_ns - scenario.start_ns)
                options.progress(ns_to_seconds(sim.time_ns), ns_to_seconds(end_ns), simulated / wall if wall > 0 else 0.0)
        status = "completed"
    except FmuCallError as failure:
        error = f"{failure} (at t = {ns_to_seconds(sim.time_ns):g} s)"
    except KeyboardInterrupt:
        status, error = "interrupted", f"interrupted by the user at t = {ns_to_seconds(sim.time_ns):g} s"
    except ScenarioError as failure:
        error = str(failure)
    finally:
        recorder.close()
        sim.close()
        wall = time.perf_counter() - started
        simulated = ns_to_seconds(sim.time_ns - scenario.start_ns)
        meta.update(
            status=status,
            error=error,
            stopped_at=ns_to_seconds(sim.time_ns),
            rows_written=recorder.rows_written,
            wall_time=wall,
            real_time_factor=simulated / wall if wall > 0 else None,
            units=recorder.units,
            real_time=None if pacer is None else pacer.summary(),
            hil=options.hil,
        )
        options.out.mkdir(parents=True, exist_ok=True)
        write_json_atomically(options.out / "metadata.json", meta)
    result = RunResult(status, ns_to_seconds(sim.time_ns), wall, meta, error)
    if status == "interrupted":
        raise KeyboardInterrupt(error)
    return result


def _end_time(scenario: Scenario, options: RunOptions, events) -> int:
    if options.stop_time is not None:
        return seconds_to_ns(options.stop_time, "--stop-time")
    if scenario.stop_ns is not None:
        return scenario.stop_ns
    if events is not None and events.end_ns is not None:
        return events.end_ns
    raise ScenarioError(f"scenario {scenario.name!r} has no stop time: give --stop-time")


def _base_metadata(scenario: Scenario, path: Path, options: RunOptions, end_ns: int, sim: Simulation) -> dict:
    return {
        "scenario": str(path.resolve()),
        "scenario_sha256": file_checksum(path),
        "scenario_name": scenario.name,
        "events": None if options.events is None else str(Path(options.events).resolve()),
        "parameter_overrides": options.overrides,
        "command": sys.argv,
        "versions": _versions(),
        "algorithm": scenario.algorithm,
        "gauss_seidel_order": list(sim.order) if scenario.algorithm == "gauss-seidel" else None,
        "start_time": ns_to_seconds(scenario.start_ns),
        "stop_time": ns_to_seconds(end_ns),
        "base_step": ns_to_seconds(scenario.base_step_ns),
        "component_steps": {name: ns_to_seconds(step) for name, step in sim.steps.items()},
        "fmus": {c.name: {"file": str(c.fmu), "guid": sim._fmus[c.name].model_description.guid,
                          "generation_tool": sim._fmus[c.name].model_description.generationTool}
                 for c in scenario.components},
        "warnings": list(sim.report.warnings),
    }
