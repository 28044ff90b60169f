"""Shared parameters: one declared value bound to parameters of several components.

In a TOML scenario:

    [shared]
    components = ["vehicle", "controller"]     # default binding: the parameter of the same name in each
    preset = "heavy"                         # optional: start from the application's named parameter set
    parameters = { "arm.length" = 4.0,       # more shared values, or preset values replaced
                   "gain" = { value = 2.0, bind = ["controller.k_p", "observer.k"] } }   # explicit binding

Every shared value is written into each bound component's parameters, so the
scenario runs (and its .ssp archive runs in libcosim or fmpy.ssp) as if it had
been written there; the declaration itself is kept for ``--set NAME=value``
(every binding), ``cosim info`` and metadata.json. ``--set component.parameter``
still sets one component's parameter only (a model-mismatch study).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import replace
from typing import Any

from .errors import ScenarioError
from .scenario import Component, Endpoint, Scenario, SharedParameter

SHARED_KEYS = {"components", "preset", "parameters"}


def parse_shared(raw: Any, where: str,
                 preset_values: Callable[[str], Mapping[str, Any]]) -> tuple[tuple[SharedParameter, ...], str | None]:
    """The [shared] table of a scenario source -> (shared parameters, preset name); every problem at once."""
    if not isinstance(raw, dict):
        raise ScenarioError(f"{where}: [shared] must be a table with keys {', '.join(sorted(SHARED_KEYS))}")
    problems = [f"{where}: shared.{k}: unknown key (allowed: {', '.join(sorted(SHARED_KEYS))})"
                for k in raw if k not in SHARED_KEYS]
    components = raw.get("components", [])
    if not (isinstance(components, list) and all(isinstance(c, str) and c for c in components)):
        problems.append(f"{where}: shared.components = {components!r}: must be a list of component names")
        components = []
    preset = raw.get("preset")
    declared: dict[str, Any] = {}
    if preset is not None:
        if not isinstance(preset, str):
            problems.append(f"{where}: shared.preset = {preset!r}: must be the name of a preset")
        else:
            declared.update(preset_values(preset))
    entries = raw.get("parameters", {})
    if not isinstance(entries, dict):
        problems.append(f"{where}: shared.parameters must be a table of name = value")
        entries = {}
    result: dict[str, SharedParameter] = {}
    for name, value in declared.items():
        result[name] = SharedParameter(name, value, _default_bindings(name, components))
    for name, entry in entries.items():
        parameter, entry_problems = _entry(name, entry, components, f"{where}: shared.parameters.{name!r}")
        problems += entry_problems
        if parameter is not None:
            result[name] = parameter
    for parameter in result.values():
        if not parameter.bindings:
            problems.append(f"{where}: shared parameter {parameter.name!r} is bound to nothing "
                            "(give shared.components or its own bind = [...])")
    if problems:
        raise ScenarioError("\n".join(problems))
    return tuple(result.values()), preset


def _default_bindings(name: str, components: list[str]) -> tuple[Endpoint, ...]:
    return tuple(Endpoint(c, name) for c in components)


def _entry(name: str, entry: Any, components: list[str], where: str) -> tuple[SharedParameter | None, list[str]]:
    if not isinstance(entry, dict):
        return SharedParameter(name, entry, _default_bindings(name, components)), []
    unknown = sorted(set(entry) - {"value", "bind"})
    if unknown or "value" not in entry:
        return None, [f"{where}: a table needs 'value' and may have 'bind' (got {sorted(entry)})"]
    bind = entry.get("bind", components)
    if not (isinstance(bind, list) and all(isinstance(b, str) and b for b in bind)):
        return None, [f"{where}: bind = {bind!r}: must be a list of 'component' or 'component.parameter'"]
    bindings = tuple(Endpoint(*b.split(".", 1)) if "." in b else Endpoint(b, name) for b in bind)
    return SharedParameter(name, entry["value"], bindings), []


def bind_shared(scenario: Scenario) -> Scenario:
    """The scenario with every shared value written into its bound components' parameters.

    ScenarioError if a binding names an unknown component, a shared name starts with a
    component's name (``--set`` could not tell them apart), or a component also sets a bound
    parameter itself (the same value written twice).
    """
    names = {c.name for c in scenario.components}
    problems = []
    for parameter in scenario.shared:
        head = parameter.name.split(".", 1)[0]
        if head in names:
            problems.append(f"shared parameter {parameter.name!r}: starts with the component name {head!r}, so "
                            f"--set {parameter.name}=... would be ambiguous; name it without the component")
        for binding in parameter.bindings:
            if binding.component not in names:
                problems.append(f"shared parameter {parameter.name!r}: bound to {binding}, but there is no component "
                                f"{binding.component!r} (components: {', '.join(sorted(names))})")
            elif binding.variable in scenario.component(binding.component).parameters:
                problems.append(f"shared parameter {parameter.name!r} and component {binding.component!r} both set "
                                f"{binding}: write it once (remove it from the component)")
    if problems:
        raise ScenarioError("\n".join(problems))
    return replace(scenario, components=_with_bound_values(scenario.components, scenario.shared))


def _with_bound_values(components: tuple[Component, ...], shared: tuple[SharedParameter, ...]) -> tuple[Component, ...]:
    extra: dict[str, dict[str, Any]] = {}
    for parameter in shared:
        for binding in parameter.bindings:
            extra.setdefault(binding.component, {})[binding.variable] = parameter.value
    return tuple(replace(c, parameters={**c.parameters, **extra.get(c.name, {})}) for c in components)


def with_parameters(scenario: Scenario, overrides: Mapping[str, Any]) -> Scenario:
    """The scenario with ``--set`` values applied: 'NAME' of a shared parameter sets every binding,
    'component.parameter' sets that component's only (applied after the shared ones)."""
    if not overrides:
        return scenario
    names = {c.name for c in scenario.components}
    shared_updates: dict[str, Any] = {}
    component_updates: dict[str, dict[str, Any]] = {}
    for key, value in overrides.items():
        component, dot, parameter = key.partition(".")
        if dot and component in names:
            component_updates.setdefault(component, {})[parameter] = value
        elif scenario.shared_parameter(key) is not None:
            shared_updates[key] = value
        else:
            shared_names = ", ".join(p.name for p in scenario.shared) or "none declared"
            raise ScenarioError(f"--set {key}: must be 'component.parameter' with a component of {sorted(names)}, "
                                f"or a shared parameter ({shared_names})")
    shared = tuple(replace(p, value=shared_updates[p.name]) if p.name in shared_updates else p for p in scenario.shared)
    components = _with_bound_values(scenario.components, tuple(p for p in shared if p.name in shared_updates))
    components = tuple(replace(c, parameters={**c.parameters, **component_updates.get(c.name, {})}) for c in components)
    return replace(scenario, components=components, shared=shared)


def parameter_record(scenario: Scenario) -> dict[str, Any]:
    """For metadata.json: every component's parameter values, and each shared parameter's value and bindings."""
    return {
        "components": {c.name: dict(c.parameters) for c in scenario.components},
        "shared": {p.name: {"value": p.value, "bound_to": [str(b) for b in p.bindings]} for p in scenario.shared},
        "preset": scenario.preset,
    }
