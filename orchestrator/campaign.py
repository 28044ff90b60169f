"""``cosim campaign``: many co-simulations with sampled parameters, on Dask, into one Parquet table.

Each run k draws its parameters from the spec (orchestrator.campaign_spec; the
draw depends on the spec's seed and k only), runs the scenario through
``orchestrator.run`` on a Dask worker, and returns one row: run, seed, the
parameters (columns "param.<component.parameter>"), status, error, the metrics
(tracking error, swing rate, tensions, slack, solve times) and the ``cosim run``
command that repeats it. A failed run is a row with its error.

Storage (``--out DIR``): every finished row is written at once to
``DIR/runs/run-NNNNN.json``; ``DIR/campaign.parquet`` is the table of all rows,
written at the end (also after an interruption); ``DIR/campaign.json`` records
the spec. Started again with the same spec and folder, a campaign skips the
runs already finished (resume). Dask: a local cluster of worker processes by
default, or the scheduler at ``scheduler`` (every worker must see the scenario
and its FMUs at the same paths and have this package installed).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import shlex
import shutil
import time
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .campaign_spec import CampaignSpec, MetricColumns
from .errors import OrchestratorError, ScenarioError
from .plotting import read_results
from .recording import write_json_atomically
from .run import RunOptions, run

PARAMETER_PREFIX = "param."


class CampaignInterrupted(OrchestratorError):
    """The campaign was interrupted; finished runs are kept and a restart resumes."""


@dataclass(frozen=True)
class RunTask:
    """Everything a worker needs for one run (plain data: it travels to the worker)."""

    index: int
    seed: int
    scenario: str
    parameters: dict[str, Any]
    stop_time: float | None
    settle_time: float | None
    metrics: MetricColumns
    folder: str
    keep_results: bool


@dataclass
class CampaignResult:
    rows: list[dict[str, Any]]
    executed: int  # runs done by this call
    skipped: int  # runs found finished in the folder
    table: Path
    summary_plot: Path | None


def run_one(task: RunTask) -> dict[str, Any]:
    """One run on a worker: its row (never raises for a failing run)."""
    started = time.perf_counter()
    row = _row_template(task)
    folder = Path(task.folder)
    try:
        result = run(Path(task.scenario), RunOptions(out=folder, stop_time=task.stop_time, overrides=task.parameters))
        row.update(status=result.status, error=result.error, stopped_at_s=result.stopped_at)
        if (folder / "results.csv").exists():
            row.update(run_metrics(folder, task.metrics, task.settle_time))
    except ScenarioError as error:
        row.update(status="failed", error=str(error))
    except Exception as error:  # noqa: BLE001 - the boundary of a run: a failure becomes its row, never a lost campaign
        row.update(status="failed", error=f"{type(error).__name__}: {error}")
    finally:
        if not task.keep_results:
            shutil.rmtree(folder, ignore_errors=True)
    row["wall_time_s"] = time.perf_counter() - started
    return row


def run_metrics(folder: Path, columns: MetricColumns, settle_time: float | None) -> dict[str, Any]:
    """Metrics of one results folder; NaN where the scenario lacks the columns.

    tracking error e(t) = |payload - reference| [m]; "settled": t >= settle_time (default:
    the last quarter of the run); swing: the largest |rate| of ``swing_rates`` [rad/s];
    slack: any tension <= 0 at any time; solve times: the distinct values of ``solve_time``.
    """
    d = read_results(folder)
    t = d["time"]
    start = settle_time if settle_time is not None else t[0] + 0.75 * (t[-1] - t[0])
    settled = t >= start
    out: dict[str, Any] = dict.fromkeys(METRICS, math.nan)
    out["slack"] = None
    axes = [f"{columns.payload}.{a}" for a in "xyz"], [f"{columns.reference}.{a}" for a in "xyz"]
    if all(c in d for c in axes[0] + axes[1]):
        error = np.sqrt(sum((d[p] - d[r]) ** 2 for p, r in zip(*axes)))
        out["tracking_rms_m"] = float(np.sqrt(np.mean(error**2)))
        out["tracking_max_settled_m"] = float(error[settled].max()) if settled.any() else math.nan
    swing = [d[c] for c in columns.swing_rates if c in d]
    if swing and settled.any():
        out["swing_max_settled_rad_s"] = float(max(np.abs(s[settled]).max() for s in swing))
    tensions = [d[c] for c in columns.tensions if c in d]
    if tensions:
        out["tension_min_n"] = float(min(s.min() for s in tensions))
        out["slack"] = bool(out["tension_min_n"] <= 0.0)
    if columns.solve_time in d:
        samples = np.unique(d[columns.solve_time][d[columns.solve_time] > 0])
        if samples.size:
            out["solve_time_median_s"] = float(np.median(samples))
            out["solve_time_max_s"] = float(samples.max())
    return out


METRICS = ("tracking_rms_m", "tracking_max_settled_m", "swing_max_settled_rad_s", "tension_min_n",
           "solve_time_median_s", "solve_time_max_s")


def _row_template(task: RunTask) -> dict[str, Any]:
    settings = [f"--set {shlex.quote(f'{k}={v}')}" for k, v in task.parameters.items()]
    stop = [] if task.stop_time is None else [f"--stop-time {task.stop_time:g}"]
    command = " ".join(["cosim run", shlex.quote(task.scenario), "--out", f"out/run-{task.index:05d}", *stop, *settings])
    row: dict[str, Any] = {"run": task.index, "seed": task.seed, "status": "failed", "error": None, "stopped_at_s": math.nan}
    row.update({PARAMETER_PREFIX + k: v for k, v in task.parameters.items()})
    row.update(dict.fromkeys(METRICS, math.nan))
    row.update(slack=None, wall_time_s=math.nan, command=command)
    return row


class CampaignStore:
    """A campaign's folder: one JSON file per finished run, the Parquet table, the spec record."""

    def __init__(self, out: Path, spec: CampaignSpec):
        self.out, self.spec = Path(out), spec
        self.runs = self.out / "runs"
        self.table = self.out / "campaign.parquet"

    def open(self) -> None:
        """Create the folder, or check that it holds this same campaign (else ScenarioError)."""
        self.runs.mkdir(parents=True, exist_ok=True)
        record = self.out / "campaign.json"
        fingerprint = _fingerprint(self.spec)
        if record.exists():
            previous = json.loads(record.read_text()).get("spec_sha256")
            if previous != fingerprint:
                raise ScenarioError(f"{self.out} holds another campaign (spec sha256 {str(previous)[:12]}..., this one "
                                    f"{fingerprint[:12]}...): give another --out")
        else:
            write_json_atomically(record, {"name": self.spec.name, "spec_sha256": fingerprint, "runs": self.spec.runs,
                                           "seed": self.spec.seed, "scenario": str(self.spec.scenario),
                                           "parameters": {k: asdict(v) for k, v in self.spec.parameters.items()}})

    def finished(self) -> set[int]:
        return {int(p.stem.split("-")[1]) for p in self.runs.glob("run-*.json")}

    def save(self, row: dict[str, Any]) -> None:
        write_json_atomically(self.runs / f"run-{row['run']:05d}.json", row)

    def rows(self) -> list[dict[str, Any]]:
        return [json.loads(p.read_text()) for p in sorted(self.runs.glob("run-*.json"))]

    def write_table(self) -> list[dict[str, Any]]:
        """campaign.parquet from every finished run (written atomically); returns the rows."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        rows = self.rows()
        columns = sorted({k for row in rows for k in row}, key=_column_order)
        table = pa.Table.from_pylist([{c: _cell(row.get(c)) for c in columns} for row in rows])
        partial = self.table.with_suffix(".parquet.partial")
        pq.write_table(table, partial)
        partial.replace(self.table)
        return rows


def run_campaign(spec: CampaignSpec, out: Path, scheduler: str | None = None, workers: int | None = None,
                 keep_results: bool = False, progress: Callable[[int, int], None] | None = None,
                 summary_parameter: str | None = None) -> CampaignResult:
    """Run every unfinished run of ``spec`` on Dask; KeyboardInterrupt -> CampaignInterrupted (rows kept)."""
    store = CampaignStore(out, spec)
    store.open()
    done = store.finished()
    tasks = [_task(spec, k, store, keep_results) for k in range(spec.runs) if k not in done]
    executed = 0
    try:
        with _dask_client(scheduler, workers) as client:
            from distributed import as_completed

            futures = {client.submit(run_one, task, key=f"{spec.name}-run-{task.index}", pure=False): task for task in tasks}
            for future in as_completed(futures):
                task = futures[future]
                store.save(_result_of(future, task))
                executed += 1
                if progress is not None:
                    progress(len(done) + executed, spec.runs)
    except KeyboardInterrupt:
        store.write_table()
        raise CampaignInterrupted(f"campaign {spec.name!r} interrupted after {len(done) + executed} of {spec.runs} runs; "
                                  f"the finished ones are in {store.table}; run the same command again to resume") from None
    rows = store.write_table()
    plot = summary_plot(rows, spec, store.out / "summary.png", summary_parameter)
    return CampaignResult(rows, executed, len(done), store.table, plot)


def _task(spec: CampaignSpec, k: int, store: CampaignStore, keep_results: bool) -> RunTask:
    return RunTask(k, spec.seed, str(spec.scenario), spec.draw(k), spec.stop_time, spec.settle_time, spec.metrics,
                   str(store.runs / f"run-{k:05d}"), keep_results)


def _result_of(future, task: RunTask) -> dict[str, Any]:
    """The row a future returned, or a failed row if its worker was lost."""
    try:
        return future.result()
    except Exception as error:  # noqa: BLE001 - a lost worker (killed, crashed) fails its run, not the campaign
        row = _row_template(task)
        row["error"] = f"worker lost: {type(error).__name__}: {error}"
        return row


@contextlib.contextmanager
def _dask_client(scheduler: str | None, workers: int | None) -> Iterator[Any]:
    from distributed import Client, LocalCluster

    if scheduler:
        try:
            client = Client(scheduler, timeout=10)
        except OSError as error:
            raise ScenarioError(f"--scheduler {scheduler}: cannot connect: {error}") from None
        with client:
            yield client
        return
    # one thread per worker process: each run holds the GIL for most of its time
    with LocalCluster(n_workers=workers or None, threads_per_worker=1, processes=True, dashboard_address=None,
                      silence_logs=40) as cluster, Client(cluster) as client:
        yield client


def summary_plot(rows: list[dict], spec: CampaignSpec, path: Path, parameter: str | None = None) -> Path | None:
    """Settled tracking error and success rate against one numeric parameter (default: the spec's first sampled one)."""
    candidates = [k for k, law in spec.parameters.items() if law.kind in ("uniform", "normal", "lognormal", "sequence")]
    name = parameter or (candidates[0] if candidates else None)
    if name is None or not rows:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = np.array([float(r.get(PARAMETER_PREFIX + name, math.nan)) for r in rows])
    ok = np.array([r["status"] == "completed" for r in rows])
    error = np.array([float(r.get("tracking_max_settled_m", math.nan)) for r in rows])
    figure, (top, bottom) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    top.plot(x[ok], error[ok], "o", label="completed")
    top.plot(x[~ok], np.zeros((~ok).sum()), "x", color="red", label="failed")
    top.set_ylabel("max tracking error, settled [m]")
    top.legend(fontsize=8)
    edges = np.linspace(np.nanmin(x), np.nanmax(x), 6) if np.nanmax(x) > np.nanmin(x) else np.array([x[0] - 0.5, x[0] + 0.5])
    which = np.clip(np.digitize(x, edges) - 1, 0, len(edges) - 2)
    rates = [ok[which == b].mean() if (which == b).any() else np.nan for b in range(len(edges) - 1)]
    bottom.bar(0.5 * (edges[1:] + edges[:-1]), rates, width=0.9 * np.diff(edges))
    bottom.set_ylim(0, 1.05)
    bottom.set_ylabel("success rate")
    bottom.set_xlabel(name)
    figure.suptitle(f"campaign {spec.name}: {len(rows)} runs")
    figure.savefig(path, dpi=100)
    plt.close(figure)
    return path


def _fingerprint(spec: CampaignSpec) -> str:
    # without the number of runs: a campaign can be extended (run k's draw depends on the seed and k only)
    data = {"scenario": str(spec.scenario), "seed": spec.seed, "stop": spec.stop_time,
            "settle": spec.settle_time, "parameters": {k: asdict(v) for k, v in sorted(spec.parameters.items())},
            "metrics": asdict(spec.metrics)}
    return hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()


def _column_order(name: str) -> tuple[int, str]:
    first = ["run", "seed", "status", "error"]
    if name in first:
        return first.index(name), name
    return (4 if name.startswith(PARAMETER_PREFIX) else 5 if name != "command" else 6), name


def _cell(value: Any) -> Any:
    """Parquet-friendly values: NaN stays a float, other non-scalars become JSON text."""
    if isinstance(value, (list, dict)):
        return json.dumps(value)
    return value
