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
from .observation import Observable, ValueReader
from .scenario import Endpoint
from .timebase import ns_to_seconds


def default_recorded(observable: Observable) -> list[Endpoint]:
    """Every output of every component (Real, Integer and Boolean)."""
    return [Endpoint(component, v.name) for component in observable.components()
            for v in observable.variables(component).values()
            if v.causality == "output" and v.type in ("Real", "Integer", "Boolean")]


def parse_recorded(spec: list[str]) -> list[Endpoint]:
    """['comp.var', 'other.*'] -> endpoints; 'component.*' means every output of it (resolved later)."""
    result = []
    for text in spec:
        component, dot, variable = text.partition(".")
        if not dot or not component or not variable:
            raise ScenarioError(f"recorded variable {text!r} must be 'component.variable' or 'component.*'")
        result.append(Endpoint(component, variable))
    return result


def resolve_recorded(observable: Observable, requested: list[Endpoint] | None) -> list[Endpoint]:
    """The endpoints to record: ``requested`` with 'comp.*' expanded (None: every output); ScenarioError
    naming every unknown component or variable."""
    everything = default_recorded(observable)
    if requested is None:
        return everything
    result, problems = [], []
    components = observable.components()
    for endpoint in requested:
        if endpoint.component not in components:
            problems.append(f"recorded variable {endpoint}: unknown component {endpoint.component!r}")
        elif endpoint.variable == "*":
            result += [e for e in everything if e.component == endpoint.component]
        elif endpoint.variable not in observable.variables(endpoint.component):
            problems.append(f"recorded variable {endpoint}: {endpoint.component} has no variable {endpoint.variable!r}")
        else:
            result.append(endpoint)
    if problems:
        raise ScenarioError("\n".join(problems))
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
        self._reader: ValueReader | None = None
        self._formats: list = []
        self._last_flush = time.monotonic()
        self._plain = True  # no String column: rows are written without the csv module
        self._by_repr = True

    def simulation_initialized(self, observable: Observable) -> None:
        """Resolve the columns, open results.csv, write the header and the initial row."""
        self.columns = resolve_recorded(observable, self._requested)
        variables = [observable.variables(e.component)[e.variable] for e in self.columns]
        self.units = {str(e): v.unit for e, v in zip(self.columns, variables)}
        self._formats = [_FORMATS[v.type] for v in variables]
        self._plain = all(v.type != "String" for v in variables)
        self._by_repr = all(v.type in ("Real", "Integer") for v in variables)  # repr is each cell's format
        self._reader = observable.reader(self.columns)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, "w", newline="")
        self._writer = csv.writer(self._file)
        self._writer.writerow(["time"] + [str(c) for c in self.columns])
        self._write_row(observable)

    def step_complete(self, observable: Observable) -> None:
        """Write a row every ``record_every`` steps."""
        if observable.step_number % self.record_every == 0:
            self._write_row(observable)

    def _write_row(self, observable: Observable) -> None:
        self.last_time = ns_to_seconds(observable.time_ns)
        values = self._reader.read()
        # Reals and Integers (the common case) are all written by repr: one map, no per-cell call
        cells = map(repr, values) if self._by_repr else [f(value) for f, value in zip(self._formats, values)]
        if self._plain:  # numbers only: no cell needs CSV quoting
            self._file.write(repr(self.last_time) + "," + ",".join(cells) + "\n")
        else:
            self._writer.writerow([repr(self.last_time), *cells])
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


#: How a value of each FMI type is written into a CSV cell (Booleans as 0/1).
_FORMATS = {"Real": repr, "Integer": str, "Boolean": lambda value: str(int(value)), "String": str}


def write_json_atomically(path: Path, data: dict) -> None:
    """Write ``data`` to ``path`` through a temporary file, so a reader never sees half a file."""
    path = Path(path)
    partial = path.with_suffix(path.suffix + ".partial")
    partial.write_text(json.dumps(data, indent=2, default=str) + "\n")
    os.replace(partial, path)
