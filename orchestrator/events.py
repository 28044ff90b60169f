"""Timed events from a file in libcosim's scenario format (YAML or JSON), so one file drives both.

    defaults:            # optional: model, variable, action used where an event omits them
      model: vehicle
      action: override
    events:
      - time: 10.0       # [s]
        variable: disturbance.fx
        value: 2.0
      - time: 15.0
        variable: disturbance.fx
        action: reset
    end: 40.0            # optional end time [s]

Actions: ``override`` (the value replaces the input), ``bias`` (the value is
added to it), ``reset`` (back to the unmodified value). Only inputs can be
modified (FMI forbids changing fixed parameters during a run): Real and Integer
ones with numbers, Boolean ones with true or false (override only).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .errors import ScenarioError
from .observation import MODIFIER_ACTIONS, Manipulable, Modifier
from .scenario import Endpoint
from .timebase import seconds_to_ns

ACTIONS = (*MODIFIER_ACTIONS, "reset")


@dataclass(frozen=True)
class Event:
    """One timed change of an input: at time_ns [ns], override, bias or reset the target."""
    time_ns: int
    target: Endpoint
    action: str
    value: Any = None


@dataclass(frozen=True)
class EventFile:
    """The events of one file, sorted by time, and its end time [ns] if it gives one."""
    events: tuple[Event, ...]
    end_ns: int | None


def load_events(path: Path) -> EventFile:
    """Parse an event file; every problem is reported at once."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as error:
        raise ScenarioError(f"event file {path}: cannot be read: {error.strerror}") from None
    data = _parse(path, text)
    if not isinstance(data, dict) or not isinstance(data.get("events", []), list):
        raise ScenarioError(f"event file {path}: must be a mapping with a list 'events'")
    defaults = data.get("defaults") or {}
    events, problems = [], []
    for k, raw in enumerate(data.get("events", []), start=1):
        try:
            events.append(_event(raw, defaults, f"event file {path}: event {k}"))
        except ScenarioError as error:
            problems.append(str(error))
    if problems:
        raise ScenarioError("\n".join(problems))
    end = data.get("end")
    return EventFile(tuple(sorted(events, key=lambda e: e.time_ns)), None if end is None else seconds_to_ns(end, f"{path}: end"))


def _event(raw: Any, defaults: dict, where: str) -> Event:
    if not isinstance(raw, dict):
        raise ScenarioError(f"{where}: must be a mapping")
    fields = {key: raw.get(key, defaults.get(key)) for key in ("model", "variable", "action")}
    missing = [key for key, value in fields.items() if value is None]
    if "time" not in raw:
        missing.insert(0, "time")
    if missing:
        raise ScenarioError(f"{where}: {', '.join(missing)} not given (neither in the event nor in defaults)")
    if fields["action"] not in ACTIONS:
        raise ScenarioError(f"{where}: action {fields['action']!r}: allowed: {', '.join(ACTIONS)}")
    if fields["action"] != "reset" and "value" not in raw:
        raise ScenarioError(f"{where}: action {fields['action']} needs a value")
    return Event(seconds_to_ns(raw["time"], f"{where}: time"), Endpoint(str(fields["model"]), str(fields["variable"])),
                 fields["action"], raw.get("value"))


def check_event_times(events: EventFile, start_ns: int, end_ns: int) -> None:
    """ScenarioError naming every event before the start time or after the end time."""
    problems = [f"event at {e.time_ns / 1e9:g} s ({e.target}): outside the run, which goes from "
                f"{start_ns / 1e9:g} s to {end_ns / 1e9:g} s" for e in events.events if not start_ns <= e.time_ns <= end_ns]
    if problems:
        raise ScenarioError("\n".join(problems))


def check_event_targets(events: EventFile, variables: dict[str, dict[str, Any]]) -> None:
    """ScenarioError naming every event on an unknown component or variable, a non-input, or a value of the
    wrong type; ``variables`` maps component -> variable name -> fmpy ScalarVariable."""
    problems = []
    for e in events.events:
        where = f"event at {e.time_ns / 1e9:g} s"
        component = variables.get(e.target.component)
        variable = None if component is None else component.get(e.target.variable)
        if component is None:
            problems.append(f"{where}: unknown model {e.target.component!r} (models: {', '.join(sorted(variables))})")
        elif variable is None:
            problems.append(f"{where}: {e.target.component} has no variable {e.target.variable!r}")
        elif variable.causality != "input":
            problems.append(f"{where}: {e.target} is a {variable.causality}; only inputs can be modified")
        elif e.action != "reset" and not _fits(variable.type, e.value, e.action):
            problems.append(f"{where}: {e.target} {e.action} value {e.value!r}: not a {variable.type} "
                            "(events modify Real and Integer inputs with numbers, Boolean ones with an override "
                            "of true or false)")
    if problems:
        raise ScenarioError("\n".join(problems))


def _fits(kind: str, value: Any, action: str) -> bool:
    if kind == "Boolean":
        return action == "override" and isinstance(value, bool)
    if kind in ("Real", "Integer"):
        number_ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        return number_ok and (kind == "Real" or float(value).is_integer())
    return False


def _parse(path: Path, text: str) -> Any:
    """The YAML or JSON document; a syntax error is one line naming the line and column (1-based)."""
    import yaml

    if path.suffix == ".json":
        try:
            return json.loads(text)
        except json.JSONDecodeError as error:
            raise ScenarioError(f"event file {path}: malformed JSON at line {error.lineno}, column {error.colno}: "
                                f"{error.msg}") from None
    try:
        return yaml.safe_load(text)
    except yaml.MarkedYAMLError as error:
        mark = error.problem_mark or error.context_mark
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        raise ScenarioError(f"event file {path}: malformed YAML{where}: {error.problem or error.context}") from None
    except yaml.YAMLError as error:
        raise ScenarioError(f"event file {path}: malformed YAML: {str(error).splitlines()[0]}") from None


class EventPlayer:
    """Manipulator applying the events of an EventFile at their times."""

    def __init__(self, events: EventFile):
        self.events = events
        self._next = 0
        self.applied: list[Event] = []

    def check(self, manipulable: Manipulable) -> None:
        """Refuse events on unknown components or variables, on non-inputs, or with values of the wrong type."""
        check_event_targets(self.events, {name: manipulable.variables(name) for name in manipulable.components()})

    def step_commencing(self, manipulable: Manipulable) -> None:
        """Apply every event due at the current time."""
        while self._next < len(self.events.events) and self.events.events[self._next].time_ns <= manipulable.time_ns:
            event = self.events.events[self._next]
            modifier = None if event.action == "reset" else Modifier(event.action, float(event.value))
            manipulable.set_modifier(event.target, modifier)
            self.applied.append(event)
            self._next += 1
