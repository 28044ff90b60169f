"""A run's results folder read back: results.csv as columns, and the engine's generic figures.

results.csv (orchestrator.recording): first column ``time`` [s], then one
column per recorded variable, named ``component.variable``.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from .errors import ScenarioError
from .outputs import writable_folder


def read_results(folder: Path) -> dict[str, np.ndarray]:
    """results.csv of a run folder as {column: values} (empty cells become NaN).

    ScenarioError naming the file if it was cut (a last row cut short, or fewer rows or fields than
    metadata.json says were written) or corrupted (a row whose field count is not the header's, as when two
    processes wrote into one file): a reader never plots part of a run as if it were all of it.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise ScenarioError(f"{folder}: not a folder (give the results folder of `cosim run`, which holds results.csv)")
    path = folder / "results.csv"
    if not path.exists():
        raise ScenarioError(f"{folder}: no results.csv (is it a results folder of `cosim run`?)")
    try:
        text = path.read_text()
        rows = list(csv.reader(text.splitlines()))
    except (OSError, UnicodeDecodeError, csv.Error) as error:
        raise ScenarioError(f"{path}: not a results file ({error})") from None
    header, rows = (rows[0], rows[1:]) if rows else (None, [])
    if not header or header[0] != "time":
        raise ScenarioError(f"{path}: not a results file of `cosim run` (its first column must be 'time')")
    check_results_shape(path, header, rows, text.endswith("\n"), read_metadata(folder))
    try:
        table = _numbers(rows)
    except ValueError as error:
        raise ScenarioError(f"{path}: not a results file of `cosim run` (a cell is not a number: {error})") from None
    table = table.reshape(-1, len(header))
    return {name: table[:, k] for k, name in enumerate(header)}


def recorded_or_read(recorded: dict[str, np.ndarray] | None, folder: Path) -> dict[str, np.ndarray]:
    """A run's columns: the recorder's copy in memory (orchestrator.recording) if it kept one, else results.csv
    read back from ``folder``."""
    return recorded if recorded is not None else read_results(folder)


def _numbers(rows: list[list[str]]) -> np.ndarray:
    """The cells as floats, empty (a value not yet known) and "None" cells NaN; ValueError for any other text."""
    try:
        return np.array(rows, dtype=float)  # every cell a number: numpy parses them at once
    except ValueError:
        return np.array([[float(v) if v not in ("", "None") else np.nan for v in row] for row in rows])


def check_results_shape(path: Path, header: list[str], rows: list[list[str]], whole_last_line: bool,
                        metadata: dict) -> None:
    """ScenarioError if the rows do not all have the header's field count, or if metadata.json (when the run
    wrote one) records another row or column count (see read_results)."""
    fields = len(header)
    uneven = [k for k, row in enumerate(rows) if len(row) != fields]
    if uneven == [len(rows) - 1] and not whole_last_line:
        raise ScenarioError(f"{path}: cut mid-row after {len(rows) - 1} whole rows (the last has "
                            f"{len(rows[-1])} of {fields} fields); the file is incomplete")
    if uneven:
        k = uneven[0]
        raise ScenarioError(f"{path}: corrupted: {len(uneven)} rows do not have the header's {fields} fields (row "
                            f"{k + 1} has {len(rows[k])}); did two runs write into this folder?")
    written, columns = metadata.get("rows_written"), metadata.get("results_columns")
    if columns is not None and columns != fields:
        raise ScenarioError(f"{path}: corrupted: {fields} columns, but metadata.json says the run wrote {columns}")
    if written is not None and written != len(rows):
        raise ScenarioError(f"{path}: holds {len(rows)} rows, but metadata.json says the run wrote {written}; "
                            "the file was cut or written by another run")


def read_metadata(folder: Path) -> dict:
    """metadata.json of a run folder ({} if it has none; ScenarioError naming it if it is not JSON)."""
    path = Path(folder) / "metadata.json"
    if not path.exists():
        return {}
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError, UnicodeDecodeError) as error:
        raise ScenarioError(f"{path}: not a metadata file of `cosim run` ({error})") from None


def plot_columns(folder: Path, out: Path | None = None) -> list[Path]:
    """The engine's figures: one PNG per component, every recorded column of it against time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder = Path(folder)
    data = read_results(folder)
    out = writable_folder(folder if out is None else Path(out))
    by_component: dict[str, list[str]] = {}
    for name in data:
        if name != "time":
            by_component.setdefault(name.partition(".")[0], []).append(name)
    if not by_component:
        raise ScenarioError(f"{folder}: results.csv has no column besides time")
    written = []
    for component, columns in by_component.items():
        figure, axes = plt.subplots(figsize=(8, 4))
        for name in columns:
            axes.plot(data["time"], data[name], label=name.partition(".")[2])
        axes.set_xlabel("time [s]")
        axes.set_title(f"{component} - {folder.name}")
        axes.grid(True, alpha=0.4)
        axes.legend(loc="best", fontsize=8)
        figure.tight_layout()
        path = out / f"{component}.png"
        figure.savefig(path, dpi=100)
        plt.close(figure)
        written.append(path)
    return written
