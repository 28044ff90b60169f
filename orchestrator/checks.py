"""Checks of a scenario against its FMUs' model descriptions, made when it is loaded.

Every problem is collected and reported at once in one ScenarioError, each
naming both ends of a bad connection: unknown component or variable, wrong
causality, type mismatch, an input fed twice, incompatible units, bad
parameters and communication steps. Algebraic loops (cycles of direct
feedthrough through connections) are returned as warnings.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from .errors import ScenarioError
from .scenario import Connection, Endpoint, Scenario
from .timebase import seconds_to_ns

BASE_UNIT_FIELDS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad", "factor", "offset")


@dataclass(frozen=True)
class CheckReport:
    """What check_scenario found besides errors: warnings and the Gauss-Seidel order."""
    warnings: tuple[str, ...]
    gauss_seidel_order: tuple[str, ...]


def check_scenario(scenario: Scenario, descriptions: dict[str, Any]) -> CheckReport:
    """Validate ``scenario``; ``descriptions`` maps component name -> fmpy ModelDescription."""
    problems: list[str] = []
    names = [c.name for c in scenario.components]
    problems += [f"component name {n!r} is used twice" for n in sorted({n for n in names if names.count(n) > 1})]
    problems += _check_steps(scenario)
    problems += check_parameters(scenario, descriptions)
    missing = _missing_components(scenario, descriptions)
    problems += [f"scenario has no component {name!r}; {count} connection(s) name it" for name, count in missing.items()]
    fed: dict[Endpoint, Connection] = {}
    for connection in scenario.connections:
        if connection.source.component in missing or connection.target.component in missing:
            continue
        problems += _check_connection(connection, descriptions)
        first = fed.get(connection.target)
        if first is not None:
            problems.append(f"{connection.target} is fed twice: by {first.source} and by {connection.source}")
        fed.setdefault(connection.target, connection)
    order = ()
    if scenario.algorithm == "gauss-seidel":
        problems += _check_order(scenario)
    if problems:
        source = f"{scenario.source}: " if scenario.source else ""
        if len(problems) == 1:  # one line
            raise ScenarioError(f"{source}scenario {scenario.name!r}: {problems[0]}")
        raise ScenarioError(f"{source}{len(problems)} problems in scenario {scenario.name!r}:\n  " + "\n  ".join(problems))
    if scenario.algorithm == "gauss-seidel":
        order = scenario.order or derive_order(scenario)
    return CheckReport(warnings=tuple(algebraic_loops(scenario, descriptions)), gauss_seidel_order=tuple(order))


def _missing_components(scenario: Scenario, descriptions: dict[str, Any]) -> dict[str, int]:
    """Component names that connections use but the scenario lacks, with how many connections name each."""
    counts: dict[str, int] = {}
    for connection in scenario.connections:
        for name in {connection.source.component, connection.target.component}:
            if name not in descriptions:
                counts[name] = counts.get(name, 0) + 1
    return counts


def _check_steps(scenario: Scenario) -> list[str]:
    problems = []
    if scenario.base_step_ns <= 0:
        problems.append(f"base step {scenario.base_step_ns / 1e9:g} s must be > 0")
        return problems
    for c in scenario.components:
        if c.step_ns is not None and (c.step_ns <= 0 or c.step_ns % scenario.base_step_ns):
            problems.append(
                f"{c.name}: communication step {c.step_ns / 1e9:g} s must be a positive integer multiple "
                f"of the base step {scenario.base_step_ns / 1e9:g} s"
            )
    if scenario.stop_ns is not None and scenario.stop_ns <= scenario.start_ns:
        problems.append(f"stop time {scenario.stop_ns / 1e9:g} s must be after the start time {scenario.start_ns / 1e9:g} s")
    return problems


def _variable(endpoint: Endpoint, descriptions: dict[str, Any]):
    description = descriptions.get(endpoint.component)
    if description is None:
        return None, f"unknown component {endpoint.component!r}"
    for v in description.modelVariables:
        if v.name == endpoint.variable:
            return v, None
    return None, f"component {endpoint.component!r} has no variable {endpoint.variable!r}"


def _check_connection(connection: Connection, descriptions: dict[str, Any]) -> list[str]:
    source, source_problem = _variable(connection.source, descriptions)
    target, target_problem = _variable(connection.target, descriptions)
    label = f"connection {connection}"
    problems = [f"{label}: {p}" for p in (source_problem, target_problem) if p]
    if problems:
        return problems
    if source.causality != "output":
        problems.append(f"{label}: {connection.source} is a {source.causality}, not an output")
    if target.causality != "input":
        problems.append(f"{label}: {connection.target} is a {target.causality}, not an input")
    if source.type != target.type:
        problems.append(f"{label}: type {source.type} of {connection.source} does not match {target.type} of {connection.target}")
    unit_problem = _unit_mismatch(source, descriptions[connection.source.component], target,
                                  descriptions[connection.target.component])
    if unit_problem:
        problems.append(f"{label}: {unit_problem}")
    return problems


def _unit_of(variable) -> str | None:
    if variable.unit is not None:
        return variable.unit
    declared = getattr(variable, "declaredType", None)
    return getattr(declared, "unit", None) if declared is not None else None


def _base(unit: str, description) -> tuple | None:
    for definition in description.unitDefinitions:
        if definition.name == unit and definition.baseUnit is not None:
            return tuple(getattr(definition.baseUnit, f) for f in BASE_UNIT_FIELDS)
    return None


def _unit_mismatch(source, source_md, target, target_md) -> str | None:
    a, b = _unit_of(source), _unit_of(target)
    if a is None or b is None or a == b:
        return None
    base_a, base_b = _base(a, source_md), _base(b, target_md)
    if base_a is not None and base_a == base_b:
        return None
    return f"unit {a!r} of {source.name} is not compatible with unit {b!r} of {target.name}"


def parameter_name_problem(scenario: Scenario, descriptions: dict[str, Any], key: str) -> str | None:
    """Why 'component.parameter' (or a shared parameter's name) cannot be set in ``scenario``, or None if it can."""
    component, dot, name = key.partition(".")
    shared = scenario.shared_parameter(key)
    if (not dot or component not in descriptions) and shared is not None:
        problems = [parameter_name_problem(scenario, descriptions, str(b)) for b in shared.bindings]
        return next((f"shared parameter {key}: {p}" for p in problems if p), None)
    if not dot or component not in descriptions:
        shared_names = f"; shared parameters: {', '.join(p.name for p in scenario.shared)}" if scenario.shared else ""
        return f"no component {component!r} (components: {', '.join(c.name for c in scenario.components)}{shared_names})"
    variable, problem = _variable(Endpoint(component, name), descriptions)
    if problem:
        return problem
    if variable.causality not in ("parameter", "input"):
        return f"{key} is a {variable.causality}; only parameters and inputs can be set"
    return None


def check_parameters(scenario: Scenario, descriptions: dict[str, Any]) -> list[str]:
    """One problem per parameter value of ``scenario`` that its FMU's declared names, types or ranges refuse."""
    problems = []
    for c in scenario.components:
        for name, value in c.parameters.items():
            variable, problem = _variable(Endpoint(c.name, name), descriptions)
            if problem:
                problems.append(f"parameter {c.name}.{name}: {problem}")
                continue
            if variable.causality not in ("parameter", "input"):
                problems.append(f"parameter {c.name}.{name}: is a {variable.causality}; only parameters and inputs can be set")
            if not _value_fits(variable.type, value):
                problems.append(f"parameter {c.name}.{name} = {value!r}: not a valid {variable.type} value")
            else:
                problems += _outside_bounds(f"parameter {c.name}.{name}", variable, value)
    return problems


def check_sample_periods(scenario: Scenario, descriptions: dict[str, Any], sample_parameters: Sequence[str]) -> None:
    """ScenarioError if a component declaring one of ``sample_parameters`` (a sample period [s]: the application's
    ModelLibrary.sample_parameters) has a communication step that does not divide that period's value; the FMU
    would refuse its first step."""
    problems = []
    for c in scenario.components:
        declared = {v.name: v for v in descriptions[c.name].modelVariables}
        for name in sample_parameters:
            if name not in declared:
                continue
            value = c.parameters.get(name, declared[name].start)
            try:
                period_ns = seconds_to_ns(float(value), f"{c.name}.{name}")
            except (TypeError, ValueError, ScenarioError):
                continue  # a bad value: check_parameters or the FMU names it
            step_ns = scenario.step_of(c.name)
            if period_ns > 0 and period_ns % step_ns:
                problems.append(f"{c.name}: communication step {step_ns / 1e9:g} s must divide {c.name}.{name} = "
                                f"{period_ns / 1e9:g} s (the component samples every {name}); choose a step that "
                                "divides it")
    if problems:
        raise ScenarioError("; ".join(problems))


def _outside_bounds(label: str, variable, value: Any) -> list[str]:
    """A problem if a number lies outside the variable's declared [min, max] (or is not finite)."""
    if variable.type not in ("Real", "Integer"):
        return []
    number = float(value)
    if not math.isfinite(number):
        return [f"{label} = {value!r}: must be a finite number"]
    low = None if variable.min is None else float(variable.min)
    high = None if variable.max is None else float(variable.max)
    if (low is not None and number < low) or (high is not None and number > high):
        allowed = f"[{'-inf' if low is None else f'{low:g}'}, {'inf' if high is None else f'{high:g}'}]"
        unit = f" {variable.unit}" if getattr(variable, "unit", None) else ""
        return [f"{label} = {value!r}{unit}: outside the FMU's declared range {allowed}"]
    return []


def _value_fits(kind: str, value: Any) -> bool:
    if kind == "Real":
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if kind == "Integer":
        return isinstance(value, int) and not isinstance(value, bool)
    if kind == "Boolean":
        return isinstance(value, bool)
    return isinstance(value, str)


def _check_order(scenario: Scenario) -> list[str]:
    if not scenario.order:
        return []
    names = {c.name for c in scenario.components}
    problems = [f"Gauss-Seidel order names unknown component {n!r}" for n in scenario.order if n not in names]
    missing = names - set(scenario.order)
    if missing:
        problems.append(f"Gauss-Seidel order misses component(s) {', '.join(sorted(missing))}")
    return problems


def derive_order(scenario: Scenario) -> tuple[str, ...]:
    """A Gauss-Seidel order from the connections: sources before their targets (Kahn's algorithm);
    a cycle is broken at the remaining component with the fewest unresolved inputs, in scenario order."""
    names = [c.name for c in scenario.components]
    feeds = {n: set() for n in names}  # component -> components it reads from
    for c in scenario.connections:
        if c.source.component != c.target.component:
            feeds[c.target.component].add(c.source.component)
    order: list[str] = []
    remaining = list(names)
    while remaining:
        ready = [n for n in remaining if not (feeds[n] & set(remaining))]
        chosen = ready[0] if ready else min(remaining, key=lambda n: len(feeds[n] & set(remaining)))
        order.append(chosen)
        remaining.remove(chosen)
    return tuple(order)


def algebraic_loops(scenario: Scenario, descriptions: dict[str, Any]) -> list[str]:
    """Cycles of direct feedthrough: input -> output inside a component, output -> input via connections."""
    edges: dict[str, set[str]] = {}
    for c in scenario.connections:
        edges.setdefault(str(c.source), set()).add(str(c.target))
    for component, md in descriptions.items():
        inputs = [v for v in md.modelVariables if v.causality == "input"]
        for unknown in md.outputs:
            depends = unknown.dependencies if unknown.dependencies is not None else inputs
            for d in depends:
                edges.setdefault(f"{component}.{d.name}", set()).add(f"{component}.{unknown.variable.name}")
    loops, state, stack = [], {}, []

    def visit(node: str) -> None:
        state[node] = "open"
        stack.append(node)
        for nxt in sorted(edges.get(node, ())):
            if state.get(nxt) == "open":
                cycle = stack[stack.index(nxt):] + [nxt]
                loops.append("algebraic loop: " + " -> ".join(cycle))
            elif nxt not in state:
                visit(nxt)
        stack.pop()
        state[node] = "done"

    for node in sorted(edges):
        if node not in state:
            visit(node)
    return loops
