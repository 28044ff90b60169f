"""Connection templates: connections written once for many components, expanded when a scenario is read.

In a TOML scenario (orchestrator.toml_scenario):

    counts = { vehicles = 3 }          # named counts for index ranges

    [[templates]]
    name = "positions"                 # named in errors and in `cosim info`
    for = { i = "1..vehicles" }        # i = 1, 2, ..., vehicles ("1..3" also; several indices: every combination)
    connections = ["vehicle{i}.x -> world.vehicle{i}.x", "vehicle{i}.y -> world.vehicle{i}.y"]

    [[templates]]
    name = "commands"
    for = { i = "1..vehicles" }
    match = "controller.vehicle{i}.* -> vehicle{i}.*"  # name matching: every output of controller named
        # vehicle{i}.NAME to the input NAME of vehicle{i}, for each NAME both FMUs declare (at least one must match)

An indexed form writes its connections once for every value of its indices; ``{i}`` (and ``{vehicles}``,
any count) are replaced in each, also with an offset: ``{i+1}``, ``{i-1}`` (neighbours in a chain). The
name-matching form reads the two FMUs' model descriptions: every output of the source component whose name
begins with the text before ``*`` is connected to the target's input named by the target's text before
``*`` plus the rest. Expansion errors name the template and the expansion (``template 'commands', i = 2:
...``). The expanded connections are plain ones: an .ssp written from the
scenario (``cosim pack``) holds them flat, as every master reads them.
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any

from .errors import ScenarioError
from .scenario import Connection, Endpoint

TEMPLATE_KEYS = {"name", "for", "connections", "match"}
RANGE = re.compile(r"^\s*(\w+)\s*\.\.\s*(\w+)\s*$")


@dataclass(frozen=True)
class Template:
    """One [[templates]] entry as read, and the connections it expanded to."""

    name: str
    indices: tuple[tuple[str, tuple[int, ...]], ...]
    text: tuple[str, ...]  # the connections or the match, as written
    expansion: tuple[Connection, ...]

    def describe(self) -> str:
        """One line: name, indices and what it writes, for `cosim info`."""
        ranges = ", ".join(f"{k} = {v[0]}..{v[-1]}" if v else f"{k} = (none)" for k, v in self.indices)
        return f"{self.name} ({ranges or 'no index'}): {'; '.join(self.text)} -> {len(self.expansion)} connections"


def parse_counts(raw: Any, where: str) -> dict[str, int]:
    """The ``counts`` table: names of whole numbers >= 0."""
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise ScenarioError(f"{where}: counts must be a table of name = whole number >= 0, e.g. {{ vehicles = 3 }}")
    bad = [(name, value) for name, value in raw.items()
           if not isinstance(value, int) or isinstance(value, bool) or value < 0]
    if bad:
        raise ScenarioError(f"{where}.{bad[0][0]} = {bad[0][1]!r}: must be a whole number >= 0")
    return dict(raw)


def index_values(text: Any, counts: Mapping[str, int], where: str) -> tuple[int, ...]:
    """'1..vehicles' (or '1..3', or a list of whole numbers) -> the values, in order."""
    if isinstance(text, list) and all(isinstance(v, int) and not isinstance(v, bool) for v in text):
        return tuple(text)
    match = RANGE.match(text) if isinstance(text, str) else None
    if match is None:
        raise ScenarioError(f"{where}: {text!r} must be a range 'FIRST..LAST' (numbers or counts) or a list of numbers")
    bounds = []
    for part in match.groups():
        if part.isdigit():
            bounds.append(int(part))
        elif part in counts:
            bounds.append(counts[part])
        else:
            known = ", ".join(sorted(counts)) or "none declared"
            raise ScenarioError(f"{where}: {part!r} in {text!r} is neither a number nor a count (counts: {known})")
    return tuple(range(bounds[0], bounds[1] + 1))


def expand_templates(raw: Any, counts: Mapping[str, int], where: str,
                     outputs_inputs: Callable[[str], tuple[set[str], set[str]]]) -> tuple[Template, ...]:
    """The [[templates]] list, each expanded (module docstring); ``outputs_inputs(component)`` gives the names
    of a component's outputs and inputs, for the name-matching form (ScenarioError for an unknown component)."""
    if raw is None:
        return ()
    if not isinstance(raw, list) or not all(isinstance(t, dict) for t in raw):
        raise ScenarioError(f"{where}: templates must be a list of tables ([[templates]])")
    return tuple(_expand(entry, k, counts, where, outputs_inputs) for k, entry in enumerate(raw, start=1))


def _expand(entry: dict, number: int, counts: Mapping[str, int], where: str,
            outputs_inputs: Callable[[str], tuple[set[str], set[str]]]) -> Template:
    name = str(entry.get("name", f"#{number}"))
    label = f"{where}: template {name!r}"
    unknown = sorted(set(entry) - TEMPLATE_KEYS)
    if unknown:
        raise ScenarioError(f"{label}: unknown key {unknown[0]!r} (allowed: {', '.join(sorted(TEMPLATE_KEYS))})")
    if ("connections" in entry) == ("match" in entry):
        raise ScenarioError(f"{label}: give either connections = [...] (indexed) or match = 'a.P* -> b.Q*'")
    loops = entry.get("for", {})
    if not isinstance(loops, dict):
        raise ScenarioError(f"{label}: for must be a table such as {{ i = \"1..count\" }}")
    indices = tuple((str(k), index_values(v, counts, f"{label}: for.{k}")) for k, v in loops.items())
    texts = tuple(entry["connections"]) if "connections" in entry else (str(entry["match"]),)
    if not all(isinstance(t, str) for t in texts):
        raise ScenarioError(f"{label}: connections must be strings 'a.out -> b.in'")
    expansion = []
    for values in _combinations(indices):
        names = {**counts, **values}
        at = f"{label}, {', '.join(f'{k} = {v}' for k, v in values.items())}" if values else label
        for text in texts:
            written = substitute(text, names, at)
            if "connections" in entry:
                expansion.append(_connection(written, at))
            else:
                expansion += _matched(written, at, outputs_inputs)
    return Template(name, indices, texts, tuple(expansion))


def _combinations(indices: tuple[tuple[str, tuple[int, ...]], ...]) -> Iterator[dict[str, int]]:
    names = [k for k, _ in indices]
    for values in itertools.product(*(v for _, v in indices)):
        yield dict(zip(names, values))


PLACEHOLDER = re.compile(r"\{\s*(\w+)\s*(?:([+-])\s*(\d+)\s*)?\}")


def substitute(text: str, names: Mapping[str, int], where: str) -> str:
    """``text`` with each ``{name}`` or ``{name+k}`` / ``{name-k}`` replaced by the index's or count's value."""
    def value(match: re.Match) -> str:
        name, sign, offset = match.groups()
        if name not in names:
            raise ScenarioError(f"{where}: {text!r} names {{{name}}}, which is neither an index nor a count")
        return str(names[name] + (int(offset) if sign == "+" else -int(offset) if sign == "-" else 0))

    return PLACEHOLDER.sub(value, text)


def _connection(text: str, where: str) -> Connection:
    source, arrow, target = text.partition("->")
    if not arrow:
        raise ScenarioError(f"{where}: {text!r} must read 'source.output -> target.input'")
    return Connection(_endpoint(source, where), _endpoint(target, where))


def _endpoint(text: str, where: str) -> Endpoint:
    component, dot, variable = text.strip().partition(".")
    if not dot or not component or not variable:
        raise ScenarioError(f"{where}: {text.strip()!r} must be 'component.variable'")
    return Endpoint(component, variable)


def _matched(text: str, where: str, outputs_inputs: Callable[[str], tuple[set[str], set[str]]]) -> list[Connection]:
    source, arrow, target = text.partition("->")
    if not arrow or source.count("*") != 1 or target.count("*") != 1 or not source.strip().endswith("*") \
            or not target.strip().endswith("*"):
        raise ScenarioError(f"{where}: match {text!r} must read 'a.PREFIX* -> b.PREFIX*' (one * at each end)")
    source_end, target_end = _endpoint(source.replace("*", "_"), where), _endpoint(target.replace("*", "_"), where)
    source_prefix, target_prefix = source_end.variable[:-1], target_end.variable[:-1]
    outputs, _ = outputs_inputs(source_end.component)
    _, inputs = outputs_inputs(target_end.component)
    found = [Connection(Endpoint(source_end.component, name),
                        Endpoint(target_end.component, target_prefix + name[len(source_prefix):]))
             for name in sorted(outputs) if name.startswith(source_prefix)
             and target_prefix + name[len(source_prefix):] in inputs]
    if not found:
        raise ScenarioError(f"{where}: match {text!r}: no output of {source_end.component} matches an input of "
                            f"{target_end.component}")
    return found
