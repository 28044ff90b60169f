"""Observers that write results as the run goes, and the run's metadata file.

results.csv: first column ``time`` [s], then one column per recorded variable
named ``component.variable``. Rows are flushed to disk at least every
``flush_interval`` wall seconds and when the recorder is closed, so a run that
fails or is interrupted keeps every completed step. Units go to metadata.json.
"""

from __future__ import annotations

import csv
import json
import os
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from .errors import OrchestratorError, ScenarioError
from .interrupts import Interrupted
from .scenario import Endpoint
from .timebase import ns_to_seconds


def default_recorded(sim) -> list[Endpoint]:
    """Every output of every component (Real, Integer and Boolean)."""
    result = []
    for component in sim.scenario.components:
        for v in sim.instances[component.name].variables.values():
            if v.causality == "output" and v.type in ("Real", "Integer", "Boolean"):
                result.append(Endpoint(component.name, v.name))
    return result


def parse_recorded(spec: list[str]) -> list[Endpoint]:
    """['plant.payload.x', 'mpc.*'] -> endpoints; 'component.*' means every output of it (resolved later)."""
    result = []
    for text in spec:
        component, dot, variable = text.partition(".")
        if not dot or not component or not variable:
            raise ScenarioError(f"recorded variable {text!r} must be 'component.variable' or 'component.*'")
        result.append(Endpoint(component, variable))
    return result


class CsvRecorder:
    """Observer writing results.csv; ``record_every`` base steps per row (1: every step)."""

    def __init__(self, path: Path, variables: list[Endpoint] | None = None, record_every: int = 1,
                 flush_interval: float = 0.5):
        self.path = Path(path)
        self._requested = variables
        self.record_every = max(1, int(record_every))
        self.flush_interval = flush_interval
        self.columns: list[Endpoint] = []
        self.units: dict[str, str | None] = {}
        self.rows_written = 0
        self.last_time: float | None = None
        self._file = None
        self._writer = None
        self._plan: list[tuple[str, list[int], Any, list[tuple[int, str]]]] = []
        self._last_flush = time.monotonic()
        self._steps = 0
        self._plain = True  # no String column: rows are written without the csv module

    def _resolve(self, sim) -> list[Endpoint]:
        if self._requested is None:
            return default_recorded(sim)
        result, problems = [], []
        everything = default_recorded(sim)
        for endpoint in self._requested:
            if endpoint.component not in sim.instances:
                problems.append(f"recorded variable {endpoint}: unknown component {endpoint.component!r}")
            elif endpoint.variable == "*":
                result += [e for e in everything if e.component == endpoint.component]
            elif endpoint.variable not in sim.instances[endpoint.component].variables:
                problems.append(f"recorded variable {endpoint}: {endpoint.component} has no variable {endpoint.variable!r}")
            else:
                result.append(endpoint)
        if problems:
            raise ScenarioError("\n".join(problems))
        return result

    def simulation_initialized(self, sim) -> None:
        self.columns = self._resolve(sim)
        by_component: dict[str, list[tuple[int, Endpoint]]] = {}
        for k, endpoint in enumerate(self.columns):
            by_component.setdefault(endpoint.component, []).append((k, endpoint))
            variable = sim.instances[endpoint.component].variables[endpoint.variable]
            self.units[str(endpoint)] = variable.unit
        self._plan = []
        for component, entries in by_component.items():
            instance = sim.instances[component]
            reals = [(k, instance.variables[e.variable].valueReference) for k, e in entries
                     if instance.variables[e.variable].type == "Real"]
            others = [(k, e.variable) for k, e in entries if instance.variables[e.variable].type != "Real"]
            block = instance.real_block([ref for _, ref in reals]) if reals else None
            self._plan.append((component, [k for k, _ in reals], block, others))
        self._plain = all(sim.instances[e.component].variables[e.variable].type != "String" for e in self.columns)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, "w", newline="")
        self._writer = csv.writer(self._file)
        self._writer.writerow(["time"] + [str(c) for c in self.columns])
        self._write_row(sim)

    def step_complete(self, sim) -> None:
        self._steps += 1
        if self._steps % self.record_every == 0:
            self._write_row(sim)

    def _write_row(self, sim) -> None:
        self.last_time = ns_to_seconds(sim.time_ns)
        row: list[str] = [""] * len(self.columns)
        for component, columns, block, others in self._plan:
            if block is not None:
                for k, value in zip(columns, block.get()):
                    row[k] = repr(value)
            if others:
                values = sim.instances[component].get_values([name for _, name in others])
                for k, name in others:
                    row[k] = str(int(values[name])) if isinstance(values[name], bool) else str(values[name])
        if self._plain:  # numbers only: no cell needs CSV quoting
            self._file.write(repr(self.last_time) + "," + ",".join(row) + "\n")
        else:
            self._writer.writerow([repr(self.last_time)] + row)
        self._after_row()

    def _after_row(self) -> None:
        self.rows_written += 1
        now = time.monotonic()
        if now - self._last_flush >= self.flush_interval:
            self._file.flush()
            self._last_flush = now

    def close(self) -> None:
        """Flush everything written so far to disk."""
        if self._file is not None and not self._file.closed:
            self._file.flush()
            os.fsync(self._file.fileno())
            self._file.close()


@contextmanager
def recorded_command(path: Path, record: dict[str, Any]) -> Iterator[dict[str, Any]]:
    """Write ``record`` to ``path`` (metadata.json) when the block ends, with how it ended.

    status 'completed', 'interrupted' (Interrupted) or 'failed' (OrchestratorError, with its
    message as error); the exception is raised again. The block may add results to the record.
    """
    record.update(status="failed", error=None)
    try:
        yield record
        record["status"] = "completed"
    except Interrupted as stop:
        record.update(status="interrupted", error=str(stop))
        raise
    except OrchestratorError as failure:
        record["error"] = str(failure)
        raise
    finally:
        write_json_atomically(path, record)


def write_json_atomically(path: Path, data: dict) -> None:
    """Write ``data`` to ``path`` through a temporary file, so a reader never sees half a file."""
    path = Path(path)
    partial = path.with_suffix(path.suffix + ".partial")
    partial.write_text(json.dumps(data, indent=2, default=str) + "\n")
    os.replace(partial, path)
