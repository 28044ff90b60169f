"""Scenario sources in TOML: the short, commented form a person writes.

    name = "loop"
    description = "a vehicle under feedback"   # optional: one line, listed by `cosim scenarios`
    base_step = 0.05            # [s]
    stop_time = 40.0            # [s]
    algorithm = "jacobi"        # or "gauss-seidel" (then optionally: order = ["controller", "vehicle", ...])
    fmu_dir = "fmus"            # optional: where FMU file names are looked up first, relative to this file
    connections = ["vehicle.x -> controller.x", ...]   # source output -> target input

    [components.vehicle]
    fmu = "Vehicle.fmu"
    step = 0.05                 # optional communication step [s] (default: base_step)
    parameters = { "mass" = 2.0 }

    [shared]                    # optional: values declared once for several components (orchestrator.shared)

    [task]                      # optional: what a successful run achieves, judged by the application
    tolerance = 0.03            # (orchestrator.verdict; names and meanings are the application's)

An FMU file name is looked for in ``fmu_dir`` (default: this file's folder),
then in the application's FMU folders (ModelLibrary.fmu_folders). ``cosim pack``
turns the file into an .ssp archive (orchestrator.ssp) that libcosim and
fmpy.ssp run; ``cosim run`` also takes it directly.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from .application import ModelLibrary
from .errors import ScenarioError
from .scenario import ALGORITHMS, Component, Connection, Endpoint, Scenario, TaskValue
from .shared import bind_shared, parse_shared
from .timebase import seconds_to_ns

TOP_KEYS = {"name", "description", "base_step", "stop_time", "start_time", "algorithm", "order", "fmu_dir", "connections",
            "components", "shared", "task"}
COMPONENT_KEYS = {"fmu", "step", "parameters"}


def parse_endpoint(text: str, where: str) -> Endpoint:
    """'component.variable.name' -> Endpoint('component', 'variable.name')."""
    component, dot, variable = text.strip().partition(".")
    if not dot or not component or not variable:
        raise ScenarioError(f"{where}: {text!r} must be 'component.variable'")
    return Endpoint(component, variable)


def parse_connection(text: str, where: str) -> Connection:
    """'a.out -> b.in' -> Connection."""
    source, arrow, target = text.partition("->")
    if not arrow:
        raise ScenarioError(f"{where}: connection {text!r} must read 'source.output -> target.input'")
    return Connection(parse_endpoint(source, where), parse_endpoint(target, where))


def load_toml_scenario(path: Path, library: ModelLibrary | None = None) -> Scenario:
    """Read a TOML scenario (presets and FMU folders from ``library``); every problem in one ScenarioError."""
    library = library or ModelLibrary()
    path = Path(path)
    try:
        data = tomllib.loads(Path(path).read_text())
    except tomllib.TOMLDecodeError as error:
        raise ScenarioError(f"{path}: malformed TOML: {error}") from None
    except OSError as error:
        raise ScenarioError(f"{path}: cannot be read: {error.strerror}") from None
    problems = [f"{path}: unknown key {k!r} (allowed: {', '.join(sorted(TOP_KEYS))})" for k in data if k not in TOP_KEYS]
    for key in ("base_step", "components"):
        if key not in data:
            problems.append(f"{path}: missing required key {key!r}")
    if problems:
        raise ScenarioError("\n".join(problems))
    folders = ((path.parent / data.get("fmu_dir", ".")).resolve(), *library.fmu_folders)
    components = tuple(_component(name, spec, folders, path) for name, spec in data["components"].items())
    connections = tuple(parse_connection(c, str(path)) for c in data.get("connections", []))
    algorithm = data.get("algorithm", "jacobi")
    if algorithm not in ALGORITHMS:
        raise ScenarioError(f"{path}: algorithm = {algorithm!r}: allowed: {', '.join(ALGORITHMS)}")
    stop = data.get("stop_time")
    shared, preset = parse_shared(data["shared"], str(path), lambda name: library.preset(name, f"{path}: shared")) \
        if "shared" in data else ((), None)
    return bind_shared(Scenario(
        name=str(data.get("name", path.stem)),
        components=components,
        connections=connections,
        base_step_ns=seconds_to_ns(data["base_step"], f"{path}: base_step"),
        stop_ns=None if stop is None else seconds_to_ns(stop, f"{path}: stop_time"),
        start_ns=seconds_to_ns(data.get("start_time", 0), f"{path}: start_time"),
        algorithm=algorithm,
        order=tuple(data.get("order", ())),
        source=path,
        shared=shared,
        preset=preset,
        description=str(data.get("description", "")),
        task=parse_task(data.get("task", {}), str(path)),
    ))


def parse_task(table: Any, where: str) -> tuple[tuple[str, TaskValue], ...]:
    """The ``[task]`` table as (name, value) pairs; ScenarioError unless it maps names to numbers, flags or words."""
    if not isinstance(table, dict):
        raise ScenarioError(f"{where}: task must be a table of name = value (numbers, true/false or strings)")
    bad = [k for k, v in table.items() if not isinstance(v, (int, float, bool, str))]
    if bad:
        raise ScenarioError(f"{where}: task.{bad[0]} = {table[bad[0]]!r}: must be a number, true/false or a string")
    return tuple((str(k), v) for k, v in table.items())


def _component(name: str, spec: Any, folders: tuple[Path, ...], path: Path) -> Component:
    where = f"{path}: components.{name}"
    if not isinstance(spec, dict):
        raise ScenarioError(f"{where}: must be a table with at least 'fmu'")
    unknown = [k for k in spec if k not in COMPONENT_KEYS]
    if unknown or "fmu" not in spec:
        raise ScenarioError(f"{where}: keys {sorted(spec)}; required 'fmu', allowed {sorted(COMPONENT_KEYS)}")
    step = spec.get("step")
    return Component(
        name=name,
        fmu=_find_fmu(str(spec["fmu"]), folders),
        step_ns=None if step is None else seconds_to_ns(step, f"{where}.step"),
        parameters=dict(spec.get("parameters", {})),
    )


def _find_fmu(name: str, folders: tuple[Path, ...]) -> Path:
    """The first of ``folders`` holding the FMU file (the first folder if none does: reported when loaded)."""
    for folder in folders:
        candidate = (folder / name).resolve()
        if candidate.exists():
            return candidate
    return (folders[0] / name).resolve()
