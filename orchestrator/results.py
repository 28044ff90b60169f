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
    """results.csv of a run folder as {column: values} (empty cells become NaN)."""
    folder = Path(folder)
    if not folder.is_dir():
        raise ScenarioError(f"{folder}: not a folder (give the results folder of `cosim run`, which holds results.csv)")
    path = folder / "results.csv"
    if not path.exists():
        raise ScenarioError(f"{folder}: no results.csv (is it a results folder of `cosim run`?)")
    try:
        with open(path, newline="") as handle:
            reader = csv.reader(handle)
            header = next(reader, None)
            rows = [row for row in reader if len(row) == len(header or ())]
    except (OSError, UnicodeDecodeError, csv.Error) as error:
        raise ScenarioError(f"{path}: not a results file ({error})") from None
    if not header or header[0] != "time":
        raise ScenarioError(f"{path}: not a results file of `cosim run` (its first column must be 'time')")
    try:
        table = np.array([[float(v) if v not in ("", "None") else np.nan for v in row] for row in rows])
    except ValueError as error:
        raise ScenarioError(f"{path}: not a results file of `cosim run` (a cell is not a number: {error})") from None
    table = table.reshape(-1, len(header))
    return {name: table[:, k] for k, name in enumerate(header)}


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
