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

    counts = { vehicles = 3 }   # optional: named counts for templates (orchestrator.templates)
    [[templates]]               # optional: connections written once for many components
    for = { i = "1..vehicles" }
    connections = ["vehicle{i}.x -> controller.vehicle{i}.x"]

    [components."vehicle{i}"]   # a component written once for every index
    for = { i = "1..vehicles" }
    fmu = "Vehicle.fmu"

    extends = "base"            # optional: start from another scenario source (a path relative to this
                                # file, or a name: NAME.toml beside it or in the application's
                                # ModelLibrary.source_folders), then override: tables merge key
                                # by key, connections and templates add to the base's, other values replace
    replace = ["shared"]        # optional, with extends: tables given here whole, not merged (dotted keys)


An FMU file name is looked for in ``fmu_dir`` (default: this file's folder),
then in the application's FMU folders (ModelLibrary.fmu_folders). ``cosim pack``
turns the file into an .ssp archive (orchestrator.ssp) that libcosim and
fmpy.ssp run; ``cosim run`` also takes it directly.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from collections.abc import Callable
from typing import Any

from .application import ModelLibrary
from .errors import ScenarioError
from .scenario import ALGORITHMS, Component, Connection, Endpoint, Scenario, TaskValue
from .shared import bind_shared, parse_shared
from .templates import expand_templates, index_values, parse_counts, substitute
from .timebase import seconds_to_ns

TOP_KEYS = {"name", "description", "base_step", "stop_time", "start_time", "algorithm", "order", "fmu_dir", "connections",
            "components", "shared", "task", "counts", "templates", "extends", "replace"}
COMPONENT_KEYS = {"fmu", "step", "parameters", "for"}
#: Lists an extending scenario adds to its base's (the others replace the base's).
ADDED_LISTS = ("connections", "templates")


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


def load_toml_scenario(path: Path, library: ModelLibrary | None = None, fmu_dir: Path | None = None) -> Scenario:
    """Read a TOML scenario (presets and FMU folders from ``library``; ``fmu_dir``: look for its FMUs there
    first); every problem in one ScenarioError."""
    library = library or ModelLibrary()
    path = Path(path)
    data = read_scenario_source(path, allowed=frozenset(library.component_generators), search=library.source_folders)
    for key in ("base_step", "components"):
        if key not in data:
            raise ScenarioError(f"{path}: missing required key {key!r}")
    folders = (*([Path(fmu_dir).resolve()] if fmu_dir is not None else []),
               (path.parent / data.get("fmu_dir", ".")).resolve(), *library.fmu_folders)
    counts = parse_counts(data.get("counts"), f"{path}: counts")
    declared = _generated(data, counts, library, path)

    def find_fmu(name: str) -> Path:
        try:
            provided = library.fmu_provider(name, counts, folders) if library.fmu_provider is not None else None
        except ScenarioError as error:
            raise ScenarioError(f"{path}: {error}") from None
        return Path(provided).resolve() if provided is not None else _find_fmu(name, folders)

    components = _with_overrides(tuple(c for name, spec in declared.items() if _is_whole(spec)
                                       for c in _components(name, spec, find_fmu, path, counts)),
                                 {name: spec for name, spec in declared.items() if not _is_whole(spec)},
                                 path)
    interface = _interface_of(components, path, library.missing_fmu_hint)
    templates = expand_templates(data.get("templates"), counts, str(path), interface)
    connections = tuple(parse_connection(c, str(path)) for c in data.get("connections", []))
    connections += tuple(c for t in templates for c in t.expansion)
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
        templates=tuple((t.describe(), t.expansion) for t in templates),
    ))


def _generated(data: dict[str, Any], counts: dict[str, int], library: ModelLibrary, path: Path) -> dict[str, Any]:
    """The [components] table under the components the application's generators make from their tables."""
    generated: dict[str, Any] = {}
    for key, generate in library.component_generators.items():
        if key in data:
            generated.update(generate(data[key], counts, f"{path}: {key}"))
    return merge_sources(generated, data["components"])


def read_scenario_source(path: Path, seen: tuple[Path, ...] = (), allowed: frozenset[str] = frozenset(),
                         search: tuple[Path, ...] = ()) -> dict[str, Any]:
    """The TOML data of ``path`` with its ``extends`` chain merged in (base first; module docstring);
    ``allowed``: top-level keys besides TOP_KEYS (the application's component generators); ``search``: folders
    where a base named without a path is looked for after the file's own."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as error:
        raise ScenarioError(f"{path}: malformed TOML: {error}") from None
    except OSError as error:
        raise ScenarioError(f"{path}: cannot be read: {error.strerror}") from None
    unknown = [k for k in data if k not in TOP_KEYS | allowed]
    if unknown:
        raise ScenarioError(f"{path}: unknown key {unknown[0]!r} (allowed: {', '.join(sorted(TOP_KEYS | allowed))})")
    if "extends" not in data:
        return data
    base = _base_source(path, data.pop("extends"), search)
    replaced = data.pop("replace", [])
    if not (isinstance(replaced, list) and all(isinstance(k, str) for k in replaced)):
        raise ScenarioError(f"{path}: replace = {replaced!r}: must list dotted table names, e.g. [\"shared\"]")
    if base.resolve() in seen or base.resolve() == path.resolve():
        chain = " -> ".join(str(p) for p in (*seen, path.resolve(), base.resolve()))
        raise ScenarioError(f"{path}: extends = {base.name!r} makes a circle: {chain}")
    merged = merge_sources(read_scenario_source(base, (*seen, path.resolve()), allowed, search), data,
                           frozenset(replaced))
    if "fmu_dir" not in data and "fmu_dir" in merged:  # the base's FMU folder, relative to the base's file
        merged["fmu_dir"] = str((base.parent / merged["fmu_dir"]).resolve())
    return merged


def _base_source(path: Path, given: Any, search: tuple[Path, ...]) -> Path:
    if not isinstance(given, str) or not given:
        raise ScenarioError(f"{path}: extends = {given!r}: must name a scenario source (a path or a name)")
    name = given if given.endswith(".toml") else f"{given}.toml"
    candidates = [path.parent / name] + ([Path(folder) / name for folder in search] if "/" not in given else [])
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    raise ScenarioError(f"{path}: extends = {given!r}: no scenario source {name} in "
                        f"{', '.join(str(c.parent) for c in candidates)}")


def merge_sources(base: dict[str, Any], override: dict[str, Any], replaced: frozenset[str] = frozenset(),
                  prefix: str = "") -> dict[str, Any]:
    """``override`` on ``base``: tables merge key by key (recursively) unless their dotted name is in
    ``replaced``, ADDED_LISTS add to the base's, any other value replaces the base's."""
    merged = dict(base)
    for key, value in override.items():
        dotted = f"{prefix}{key}"
        if isinstance(value, dict) and isinstance(merged.get(key), dict) and dotted not in replaced:
            merged[key] = merge_sources(merged[key], value, replaced, f"{dotted}.")
        elif key in ADDED_LISTS and isinstance(value, list) and isinstance(merged.get(key), list):
            merged[key] = [*merged[key], *value]
        else:
            merged[key] = value
    return merged


def _interface_of(components: tuple[Component, ...], path: Path, missing_hint: str):
    """outputs_inputs(component name) for the name-matching templates: from the FMU's model description."""
    by_name = {c.name: c for c in components}
    cache: dict[str, tuple[set[str], set[str]]] = {}

    def outputs_inputs(name: str) -> tuple[set[str], set[str]]:
        if name not in by_name:
            raise ScenarioError(f"{path}: a template names component {name!r}, which the scenario does not have "
                                f"(components: {', '.join(by_name)})")
        if name not in cache:
            from fmpy import read_model_description

            fmu = by_name[name].fmu
            if not fmu.exists():
                raise ScenarioError(f"{path}: a name-matching template needs the variables of {name}'s FMU, and "
                                    f"the file is not found: {fmu} ({missing_hint})")
            try:
                variables = read_model_description(str(fmu)).modelVariables
            except Exception as error:  # noqa: BLE001 - a missing or broken FMU, named
                raise ScenarioError(f"{path}: a name-matching template needs {fmu}'s variables: {error}") from None
            cache[name] = ({v.name for v in variables if v.causality == "output"},
                           {v.name for v in variables if v.causality == "input"})
        return cache[name]

    return outputs_inputs


def parse_task(table: Any, where: str) -> tuple[tuple[str, TaskValue], ...]:
    """The ``[task]`` table as (name, value) pairs; ScenarioError unless it maps names to numbers, flags or words."""
    if not isinstance(table, dict):
        raise ScenarioError(f"{where}: task must be a table of name = value (numbers, true/false or strings)")
    bad = [k for k, v in table.items() if not isinstance(v, (int, float, bool, str))]
    if bad:
        raise ScenarioError(f"{where}: task.{bad[0]} = {table[bad[0]]!r}: must be a number, true/false or a string")
    return tuple((str(k), v) for k, v in table.items())


def _is_whole(spec: Any) -> bool:
    """A component declared with its FMU (else: an override of one declared elsewhere, e.g. by a template)."""
    return not isinstance(spec, dict) or "fmu" in spec or "for" in spec


def _with_overrides(components: tuple[Component, ...], overrides: dict[str, dict], path: Path
                    ) -> tuple[Component, ...]:
    """``components`` with each override (a table without ``fmu``: parameters and step, merged key by key)
    applied to the component of its name; ScenarioError naming an override of no component."""
    by_name = {c.name: c for c in components}
    for name, spec in overrides.items():
        where = f"{path}: components.{name}"
        if name not in by_name:
            raise ScenarioError(f"{where}: has no 'fmu' and overrides no component (components: {', '.join(by_name)})")
        unknown = sorted(set(spec) - {"parameters", "step"})
        if unknown:
            raise ScenarioError(f"{where}: an override may set parameters and step only, not {unknown[0]!r}")
        base = by_name[name]
        step = spec.get("step")
        by_name[name] = Component(base.name, base.fmu, base.step_ns if step is None else seconds_to_ns(step, where),
                                  {**base.parameters, **dict(spec.get("parameters", {}))})
    return tuple(by_name.values())


def _components(name: str, spec: Any, find_fmu: Callable[[str], Path], path: Path,
                counts: dict[str, int]) -> list[Component]:
    """The component ``name``, or with ``for`` one per index value (``{i}`` replaced in its name, FMU file
    name and string parameters)."""
    where = f"{path}: components.{name}"
    if not isinstance(spec, dict):
        raise ScenarioError(f"{where}: must be a table with at least 'fmu'")
    unknown = [k for k in spec if k not in COMPONENT_KEYS]
    if unknown or "fmu" not in spec:
        raise ScenarioError(f"{where}: keys {sorted(spec)}; required 'fmu', allowed {sorted(COMPONENT_KEYS)}")
    if "for" not in spec:
        return [_component(name, spec, find_fmu, where)]
    loops = spec["for"]
    if not isinstance(loops, dict) or len(loops) != 1:
        raise ScenarioError(f"{where}: for must name one index, e.g. {{ i = \"1..count\" }}")
    (index, text), = loops.items()
    found = []
    for value in index_values(text, counts, f"{where}: for.{index}"):
        names = {**counts, index: value}
        at = f"{where}, {index} = {value}"
        concrete = {k: (substitute(v, names, at) if isinstance(v, str) else v) for k, v in spec.items() if k != "for"}
        concrete["parameters"] = {k: (substitute(v, names, at) if isinstance(v, str) else v)
                                  for k, v in spec.get("parameters", {}).items()}
        found.append(_component(substitute(name, names, at), concrete, find_fmu, at))
    return found


def _component(name: str, spec: dict, find_fmu: Callable[[str], Path], where: str) -> Component:
    step = spec.get("step")
    return Component(
        name=name,
        fmu=find_fmu(str(spec["fmu"])),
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
