"""Observers that write results as the run goes, and the run's metadata file.

results.csv: first column ``time`` [s], then one column per recorded variable
named ``component.variable``. Rows are flushed to disk at least every
``flush_interval`` wall seconds and when the recorder is closed, so a run that
fails or is interrupted keeps every completed step. Units go to metadata.json.
A number is written as the shortest text that reads back as the same float (orjson's format, e.g. 0.00001,
1e+16; a row holding nan or inf is written by Python's repr, the only one with text for those).

The recorder also keeps the numbers it wrote, up to ``memory_cells`` cells (MEMORY_CELLS: 32 MiB of float64),
so that the run's judge and a campaign's metrics get them without reading results.csv back (``recorded()``).
Kept ``in_memory_only``, the rows go to the file only if they outgrow that memory (then all of them, and the
rest as they come); a run whose results are thrown away afterwards (a campaign's) writes none.
"""

from __future__ import annotations

import csv
import json
import os
import time
from array import array
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import orjson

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


def number_row(time_s: float, values: list) -> str:
    """The CSV row ``time_s,values...\\n`` of floats and ints, each cell the shortest text that reads back as
    the same number: orjson's (its float format is shortest round-trip), or repr where orjson has none
    (nan and inf, which it writes as null; an int beyond 64 bits)."""
    try:
        text = orjson.dumps([time_s, *values])
    except orjson.JSONEncodeError:
        text = b"null"
    if b"null" in text:
        return ",".join(map(repr, [time_s, *values])) + "\n"
    return text[1:-1].decode("ascii") + "\n"


#: The most cells (time included) a recorder keeps in memory besides writing them: 32 MiB of float64.
MEMORY_CELLS = 4 * 1024 * 1024


class CsvRecorder:
    """Observer writing results.csv; ``record_every`` base steps per row (1: every step); see the module
    docstring for the copy it keeps in memory."""

    def __init__(self, path: Path, variables: list[Endpoint] | None = None, record_every: int = 1,
                 flush_interval: float = 0.5, memory_cells: int = MEMORY_CELLS, in_memory_only: bool = False):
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
        self._memory_cells = memory_cells
        self._memory: array | None = array("d")  # the rows as numbers (None: given up, see _keep)
        self._deferred = in_memory_only  # rows not yet written to the file (kept in memory only)

    def simulation_initialized(self, observable: Observable) -> None:
        """Resolve the columns, open results.csv, write the header and the initial row."""
        self.columns = resolve_recorded(observable, self._requested)
        variables = [observable.variables(e.component)[e.variable] for e in self.columns]
        self.units = {str(e): v.unit for e, v in zip(self.columns, variables)}
        self._formats = [_FORMATS[v.type] for v in variables]
        self._plain = all(v.type != "String" for v in variables)
        self._by_repr = all(v.type in ("Real", "Integer") for v in variables)  # repr is each cell's format
        if not self._plain:  # a String column has no number to keep: the file is the only copy
            self._memory, self._deferred = None, False
        self._reader = observable.reader(self.columns)
        if not self._deferred:
            self._open_file()
        self._write_row(observable)

    def _open_file(self) -> None:
        """Create results.csv with its header."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, "w", newline="")
        self._writer = csv.writer(self._file)
        self._writer.writerow(["time"] + [str(c) for c in self.columns])

    def step_complete(self, observable: Observable) -> None:
        """Write a row every ``record_every`` steps."""
        if observable.step_number % self.record_every == 0:
            self._write_row(observable)

    def _write_row(self, observable: Observable) -> None:
        self.last_time = ns_to_seconds(observable.time_ns)
        values = self._reader.read()
        self._keep(values)
        if not self._deferred:
            self._write_cells(self.last_time, values)
        self._after_row()

    def _write_cells(self, time_s: float, values: list) -> None:
        """One row of results.csv."""
        if self._by_repr:  # Reals and Integers (the common case): the whole row in one call
            self._file.write(number_row(time_s, values))
            return
        cells = [f(value) for f, value in zip(self._formats, values)]
        if self._plain:  # numbers only: no cell needs CSV quoting
            self._file.write(repr(time_s) + "," + ",".join(cells) + "\n")
        else:
            self._writer.writerow([repr(time_s), *cells])

    def _keep(self, values: list) -> None:
        """Add the row to the copy in memory; past ``memory_cells`` (or for a value that is no number) the copy
        is given up, after the deferred rows have gone to the file."""
        if self._memory is None:
            return
        if len(self._memory) + 1 + len(values) <= self._memory_cells:
            try:
                self._memory.append(self.last_time)
                self._memory.extend(values)
                return
            except TypeError:  # None: a value not known yet
                del self._memory[len(self._memory) - (len(self._memory) % (1 + len(self.columns))):]
        if self._deferred:
            self._spill()
        self._memory = None

    def _spill(self) -> None:
        """Write every row kept in memory only to results.csv; from now on rows go to the file as they come."""
        self._open_file()
        width = 1 + len(self.columns)
        kinds = [float if f is repr else int for f in self._formats]  # Integers and Booleans were stored exactly
        for start in range(0, len(self._memory), width):
            row = self._memory[start:start + width]
            self._write_cells(row[0], [kind(v) for kind, v in zip(kinds, row[1:])])
        self._deferred = False

    def recorded(self) -> dict[str, Any] | None:
        """The rows written as {column: numpy array} (results.csv's columns, as read_results gives them), or None
        if the recorder did not keep them all (more than ``memory_cells``, a String column)."""
        if self._memory is None:
            return None
        import numpy as np

        table = np.frombuffer(self._memory, dtype=float).reshape(-1, 1 + len(self.columns)).copy()
        return {name: table[:, k] for k, name in enumerate(["time", *map(str, self.columns)])}

    def _after_row(self) -> None:
        self.rows_written += 1
        now = time.monotonic()
        if self._file is not None and now - self._last_flush >= self.flush_interval:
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
