"""``cosim campaign``: many co-simulations with sampled parameters, on Dask, into one Parquet table.

Each run k draws its parameters from the spec (orchestrator.campaign_spec; the
draw depends on the spec's seed and k only), runs the scenario through
``orchestrator.run`` on a Dask worker, and returns one row: run, seed, the
parameters (columns "param.<component.parameter>"), status, error, the metrics
of the spec's metric set (orchestrator.application.MetricSet, registered by the
application) and the ``cosim run`` command that repeats it. A failed run is a
row with its error.

Storage (``--out DIR``): every finished row is written at once to
``DIR/runs/run-NNNNN.json``; ``DIR/campaign.parquet`` is the table of all rows,
written at the end (also after an interruption); ``DIR/campaign.json`` records
the spec. Started again with the same spec and folder, a campaign skips the
runs already finished (resume).

Dask (orchestrator.cluster): a local cluster over TLS with credentials made
for the campaign, or the scheduler at ``scheduler``. Workers need no shared
filesystem, only this package installed: the scenario travels as one archive
(a TOML scenario is packed into DIR/scenario.ssp first), sent once to every
worker and kept there content-addressed in the cache; each run works in a
temporary folder of its worker, and its row (and with ``keep_results`` its
results.csv and metadata.json) comes back through Dask.

Speed: a worker keeps the FMUs it loaded from run to run
(orchestrator.cluster.InstanceReuse: fmi2Reset between runs; with
``reuse_instances`` False, ``--fresh-instances``, anew every run), and without
``keep_results`` a run's rows stay in memory for its verdict and metrics
(orchestrator.recording): no results.csv is written and read back.

Time limits: each run ends as failed after ``run_timeout`` seconds of wall
time (default: RUN_TIMEOUT_FACTOR times its simulated time, at least
MIN_RUN_TIMEOUT_S); the campaign ends (exit 1, finished rows kept) when no run
has finished for ``no_progress_timeout`` seconds (default: twice the run
timeout plus a minute): a stuck or lost worker never leaves it waiting without
a word. An interrupt always ends it as interrupted (exit 130), also when it
arrives as the last runs finish.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import shlex
import shutil
import tempfile
import time
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .application import MetricSet, ModelLibrary
from .campaign_spec import CampaignSpec
from .checks import check_parameters, parameter_name_problem
from .archives import folder_entries, write_reproducible_zip
from .cluster import (ArchiveShipment, ClusterOptions, InstanceReuse, ShippedArchive, dask_client, remote_security,
                      shipped_archive, worker_pool)
from .errors import OrchestratorError, ScenarioError
from .interrupts import Interrupted, InterruptFlag
from .master import load_fmus
from .outputs import locked_folder, prepare_output, writable_folder
from .recording import write_json_atomically
from .packing import pack_scenario
from .run import FINISHED, RunOptions, find_scenario, load_scenario, run
from .scenario import Scenario
from .shared import with_parameters
from .timebase import ns_to_seconds

PARAMETER_PREFIX = "param."
#: What a campaign writes into its folder (removed by --overwrite when the folder holds another campaign).
CAMPAIGN_FILES = ("campaign.json", "campaign.parquet", "campaign.parquet.partial", "summary.png", "metadata.json",
                  "runs", ".dask-scratch")


@dataclass(frozen=True)
class RunTask:
    """Everything a worker needs for one run (plain data: it travels to the worker)."""

    index: int
    seed: int
    scenario: str  # as the spec names it (for the row's command)
    parameters: dict[str, Any]
    stop_time: float | None
    settle_time: float | None
    metrics: MetricSet
    metric_options: dict[str, Any]
    keep_results: bool
    library: ModelLibrary
    run_timeout: float  # [s] of wall time
    reuse_instances: bool = True  # take the worker's InstancePool (orchestrator.cluster.worker_pool)


@dataclass
class CampaignResult:
    """What run_campaign did: the rows, how many runs it ran and skipped, the files it wrote."""
    rows: list[dict[str, Any]]
    executed: int  # runs done by this call
    skipped: int  # runs found finished in the folder
    table: Path
    summary_plot: Path | None


def run_one(task: RunTask, digest: str) -> dict[str, Any]:
    """One run on a worker, in a temporary folder there: its row (never raises for a failing run), with the
    run's files under FILES_KEY when the task keeps results."""
    started = time.perf_counter()
    row = _row_template(task)
    with tempfile.TemporaryDirectory(prefix=f"cosim-campaign-run-{task.index}-") as scratch:
        folder = Path(scratch) / "run"
        try:
            result = run(shipped_archive(digest), RunOptions(
                out=folder, stop_time=task.stop_time, overrides=task.parameters, library=task.library,
                wall_limit=task.run_timeout, write_results=task.keep_results,
                pool=worker_pool() if task.reuse_instances else None))
            row.update(status=result.status, error=result.verdict.reason if result.verdict.degraded else result.error,
                       stopped_at_s=result.stopped_at)
            if result.recorded is not None or (folder / "results.csv").exists():
                row.update(task.metrics.compute(result.results(folder), task.metric_options, task.settle_time))
        except ScenarioError as error:
            row.update(status="failed", error=str(error))
        except Exception as error:  # noqa: BLE001 - the boundary of a run: a failure becomes its row, never a lost campaign
            row.update(status="failed", error=f"{type(error).__name__}: {error}")
        if task.keep_results:
            row[FILES_KEY] = {p.name: p.read_bytes() for p in sorted(folder.glob("*")) if p.is_file()}
    row["wall_time_s"] = time.perf_counter() - started
    return row


FILES_KEY = "_files"  # a row's run files on their way back from the worker (written to OUT/runs/, not stored)


def _row_template(task: RunTask) -> dict[str, Any]:
    settings = [f"--set {shlex.quote(f'{k}={v}')}" for k, v in task.parameters.items()]
    stop = [] if task.stop_time is None else [f"--stop-time {task.stop_time:g}"]
    command = " ".join(["cosim run", shlex.quote(task.scenario), "--out", f"out/run-{task.index:05d}", *stop, *settings])
    row: dict[str, Any] = {"run": task.index, "seed": task.seed, "status": "failed", "error": None, "stopped_at_s": math.nan}
    row.update({PARAMETER_PREFIX + k: v for k, v in task.parameters.items()})
    row.update(dict.fromkeys(task.metrics.metrics, math.nan))
    row.update(wall_time_s=math.nan, command=command)
    return row


class CampaignStore:
    """A campaign's folder: one JSON file per finished run, the Parquet table, the spec record."""

    def __init__(self, out: Path, spec: CampaignSpec):
        self.out, self.spec = Path(out), spec
        self.runs = self.out / "runs"
        self.table = self.out / "campaign.parquet"

    def open(self, overwrite: bool = False) -> None:
        """Create the folder, or check that it holds this same campaign (resumed).

        Another campaign's folder is refused (ScenarioError) unless ``overwrite``,
        which removes that campaign's files first.
        """
        writable_folder(self.out)
        record = self.out / "campaign.json"
        fingerprint = _fingerprint(self.spec)
        previous = _recorded_fingerprint(record)
        if previous is not None and previous != fingerprint:
            if not overwrite:
                raise ScenarioError(f"--out {self.out} holds another campaign (spec sha256 {str(previous)[:12]}..., "
                                    f"this one {fingerprint[:12]}...): give another folder, or --overwrite to replace it")
            prepare_output(self.out, CAMPAIGN_FILES, overwrite=True)
        elif previous is None:
            prepare_output(self.out, CAMPAIGN_FILES, overwrite)
        self.runs.mkdir(parents=True, exist_ok=True)
        if previous != fingerprint:
            write_json_atomically(record, {"name": self.spec.name, "spec_sha256": fingerprint, "runs": self.spec.runs,
                                           "seed": self.spec.seed, "scenario": str(self.spec.scenario),
                                           "parameters": {k: asdict(v) for k, v in self.spec.parameters.items()}})

    def finished(self, keep_failed: bool = False) -> set[int]:
        """Runs whose rows are stored: the completed ones, and the failed ones too with ``keep_failed``."""
        return {row["run"] for row in self.rows() if keep_failed or row.get("status") in FINISHED}

    def save(self, row: dict[str, Any]) -> None:
        """Store one finished run's row (atomically), and the run's files it brought back in OUT/runs/run-NNNNN/."""
        files = row.pop(FILES_KEY, None)
        if files is not None:
            folder = self.runs / f"run-{row['run']:05d}"
            folder.mkdir(parents=True, exist_ok=True)
            for name, data in files.items():
                (folder / name).write_bytes(data)
        write_json_atomically(self.runs / f"run-{row['run']:05d}.json", row)

    def rows(self) -> list[dict[str, Any]]:
        """Every stored row, by run number."""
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


@dataclass
class CampaignOptions:
    """How a campaign runs besides its spec."""

    scheduler: str | None = None  # an existing Dask scheduler's address; None: a local cluster
    workers: int | None = None  # worker processes of the local cluster (None: one per core)
    keep_results: bool = False  # keep every run's results folder in OUT/runs/
    keep_failed: bool = False  # on resume, keep failed rows instead of running them again
    overwrite: bool = False  # replace another campaign found in the folder
    progress: Callable[[int, int], None] | None = None  # (finished, total)
    summary_parameter: str | None = None  # x axis of the summary plot
    interrupt: InterruptFlag = field(default_factory=InterruptFlag)
    library: ModelLibrary = field(default_factory=ModelLibrary)  # what the runs' scenarios may use
    tls_ca_file: Path | None = None  # a tls:// scheduler's credentials (orchestrator.cluster)
    tls_cert: Path | None = None
    tls_key: Path | None = None
    run_timeout: float | None = None  # [s] of wall time per run (None: from the scenario's stop time)
    no_progress_timeout: float | None = None  # [s] without a finished run (None: twice the run timeout + 60 s)
    reuse_instances: bool = True  # a worker keeps its FMUs loaded from run to run (fmi2Reset between runs)

    def cluster(self) -> ClusterOptions:
        """Where the runs go."""
        return ClusterOptions(self.scheduler, self.workers, self.tls_ca_file, self.tls_cert, self.tls_key)

    def check(self) -> None:
        """ScenarioError for a timeout that is not a finite time > 0."""
        for flag, value in (("--run-timeout", self.run_timeout), ("--no-progress-timeout", self.no_progress_timeout)):
            if value is not None and not (math.isfinite(value) and value > 0):
                raise ScenarioError(f"{flag} {value!r} s: must be a finite time > 0")


def run_campaign(spec: CampaignSpec, out: Path, options: CampaignOptions | None = None) -> CampaignResult:
    """Run every unfinished run of ``spec`` on Dask into ``out`` (see the module docstring).

    The spec's parameters are checked against the scenario first (ScenarioError
    before any run). An interrupt raises Interrupted once the table holds every
    finished row; OUT/metadata.json records how the campaign ended.
    """
    options = options or CampaignOptions()
    options.check()
    units = check_spec_against_scenario(spec, options.library)
    if options.scheduler:
        remote_security(options.cluster())  # a bad address or missing credentials: before anything is written
    with locked_folder(out):
        return _run_locked(spec, CampaignStore(out, spec), options, units)


#: The default per-run timeout: this many times the run's simulated time, at least MIN_RUN_TIMEOUT_S [s].
RUN_TIMEOUT_FACTOR = 10.0
MIN_RUN_TIMEOUT_S = 60.0


def _timeouts(spec: CampaignSpec, options: CampaignOptions) -> tuple[float, float]:
    """(per-run, no-progress) timeouts [s] of wall time (the module docstring)."""
    if options.run_timeout is not None:
        per_run = options.run_timeout
    else:
        scenario = load_scenario(spec.scenario, options.library)
        stop = spec.stop_time if spec.stop_time is not None else (
            ns_to_seconds(scenario.stop_ns - scenario.start_ns) if scenario.stop_ns is not None else 0.0)
        per_run = max(MIN_RUN_TIMEOUT_S, RUN_TIMEOUT_FACTOR * stop)
    return per_run, options.no_progress_timeout or 2.0 * per_run + 60.0


def _run_locked(spec: CampaignSpec, store: "CampaignStore", options: CampaignOptions, units: dict[str, str]
                ) -> CampaignResult:
    """run_campaign in its locked folder."""
    store.open(options.overwrite)
    done = store.finished(options.keep_failed)
    per_run, no_progress = _timeouts(spec, options)
    tasks = [_task(spec, k, options, per_run) for k in range(spec.runs) if k not in done]
    archive = ShippedArchive.of(_campaign_archive(spec, store, options.library))
    executed = 0
    started = time.perf_counter()
    try:
        with dask_client(options.cluster(), store.out / DASK_SCRATCH) as client:
            for row in _results(client, spec, tasks, archive, options.interrupt, no_progress):
                store.save(row)
                executed += 1
                if options.progress is not None:
                    options.progress(len(done) + executed, spec.runs)
        options.interrupt.raise_if_requested()  # a signal as the last runs finished is still an interrupt
    except Interrupted as stop:
        rows = store.write_table()
        _write_metadata(store, rows, "interrupted", str(stop), time.perf_counter() - started)
        raise Interrupted(stop.signum, f"after {len(done) + executed} of {spec.runs} runs; the finished ones are in "
                                       f"{store.table}; run the same command again to resume") from None
    except NoProgress as stuck:
        rows = store.write_table()
        _write_metadata(store, rows, "failed", str(stuck), time.perf_counter() - started)
        raise OrchestratorError(f"{stuck}; the {len(done) + executed} finished runs are in {store.table}; run the "
                                "same command again to resume") from None
    finally:
        shutil.rmtree(store.out / DASK_SCRATCH, ignore_errors=True)
    rows = store.write_table()
    plot = summary_plot(rows, spec, store.out / "summary.png", options.summary_parameter, units)
    _write_metadata(store, rows, "completed", None, time.perf_counter() - started)
    return CampaignResult(rows, executed, len(done), store.table, plot)


def _campaign_archive(spec: CampaignSpec, store: "CampaignStore", library: ModelLibrary) -> Path:
    """The scenario as one archive for the workers: an .ssp as it is; a TOML scenario packed into
    OUT/scenario.ssp with its FMUs; a folder (or a .ssd in one) zipped into OUT/scenario.ssp."""
    path = find_scenario(Path(spec.scenario), library)
    if path.suffix == ".ssp":
        return path
    target = store.out / "scenario.ssp"
    if path.suffix == ".toml":
        return pack_scenario(path, target, None, library)
    folder = path if path.is_dir() else path.parent
    return write_reproducible_zip(target, folder_entries(folder))


class NoProgress(Exception):
    """No run finished within the no-progress timeout."""


POLL_INTERVAL_S = 0.2  # how often the wait for runs looks for an interrupt


def _results(client: Any, spec: CampaignSpec, tasks: list[RunTask], archive: ShippedArchive,
             interrupt: InterruptFlag, no_progress: float) -> Iterator[dict[str, Any]]:
    """The rows of ``tasks`` as they finish; Interrupted (remaining runs cancelled) once a signal arrives,
    NoProgress when none has finished for ``no_progress`` seconds."""
    from distributed import wait

    client.register_plugin(ArchiveShipment(archive))  # once to every worker, also to those that join later
    client.register_plugin(InstanceReuse())
    futures = {client.submit(run_one, task, archive.digest, key=f"{spec.name}-run-{task.index}", pure=False): task
               for task in tasks}
    pending = set(futures)
    last_progress = time.monotonic()
    try:
        while pending:
            interrupt.raise_if_requested()
            if time.monotonic() - last_progress > no_progress:
                raise NoProgress(f"no run finished in {no_progress:g} s ({len(pending)} waiting): the workers are "
                                 "stuck, lost or too slow (--no-progress-timeout, --run-timeout)")
            try:
                done, pending = wait(pending, timeout=POLL_INTERVAL_S, return_when="FIRST_COMPLETED")
            except TimeoutError:  # none finished within the poll interval (distributed raises, not returns)
                continue
            for future in done:
                interrupt.raise_if_requested()
                last_progress = time.monotonic()
                yield _result_of(future, futures[future])
    finally:
        if pending:
            client.cancel(list(pending))


def check_settle_time(spec: CampaignSpec, scenario: Scenario) -> None:
    """ScenarioError if the settled metrics' window would be empty: settle_time at or after the runs' end."""
    stop = spec.stop_time if spec.stop_time is not None else (
        None if scenario.stop_ns is None else ns_to_seconds(scenario.stop_ns))
    if spec.settle_time is not None and stop is not None and spec.settle_time >= stop:
        raise ScenarioError(f"{spec.name}: settle_time = {spec.settle_time:g} s: must be before the runs' stop time "
                            f"{stop:g} s (the settled metrics would have no samples)")


def check_spec_against_scenario(spec: CampaignSpec, library: ModelLibrary | None = None) -> dict[str, str]:
    """ScenarioError (one line) if any run's parameters name an unknown component or parameter,
    or hold a value the FMU's declared type or range refuses; else the unit of each sampled parameter."""
    scenario = load_scenario(spec.scenario, library)
    check_settle_time(spec, scenario)
    fmus = load_fmus(scenario, (library or ModelLibrary()).missing_fmu_hint)
    descriptions = {c.name: fmus[c.name].model_description for c in scenario.components}
    unknown = [f"{name!r}: {problem}" for name in sorted(spec.parameters)
               for problem in [parameter_name_problem(scenario, descriptions, name)] if problem]
    if unknown:
        raise ScenarioError(f"{spec.name}: the scenario refuses parameter {unknown[0]}"
                            + (f" (and {len(unknown) - 1} more)" if len(unknown) > 1 else ""))
    refused = [(k, problem) for k in range(spec.runs)
               for problem in check_parameters(with_parameters(scenario, spec.draw(k)), descriptions)[:1]]
    if refused:
        k, problem = refused[0]
        raise ScenarioError(f"{spec.name}: {len(refused)} of {spec.runs} runs draw values the scenario refuses; "
                            f"the first, run {k}: {problem}")
    return {name: _unit(scenario, descriptions, name) for name in spec.parameters}


def _unit(scenario, descriptions: dict, name: str) -> str:
    """The declared unit of a parameter ('component.parameter' or a shared one's first binding), '' if none."""
    shared = scenario.shared_parameter(name)
    endpoint = str(shared.bindings[0]) if shared is not None else name
    component, _, variable = endpoint.partition(".")
    found = [v for v in descriptions[component].modelVariables if v.name == variable] if component in descriptions else []
    return (found[0].unit or "") if found else ""


def failure_summary(rows: list[dict[str, Any]], status: str = "failed") -> list[tuple[int, str]]:
    """(count, message) of the rows of ``status`` ('failed': the error; 'degraded': the verdict's reasons), most
    frequent first; times and the numbers of a verdict are taken out of the messages so that alike runs group."""
    counts: dict[str, int] = {}
    for row in rows:
        if row.get("status") == status or (status == "failed" and row.get("status") not in FINISHED):
            message = re.sub(r"\s*\(?at t = [-+0-9.e]+ s\)?", "", str(row.get("error")))
            if status == "degraded":
                message = re.sub(r"[-+]?\d+\.?\d*(?:e[-+]?\d+)?", "#", message)
            counts[message] = counts.get(message, 0) + 1
    return sorted(((n, m) for m, n in counts.items()), key=lambda item: (-item[0], item[1]))


def _write_metadata(store: CampaignStore, rows: list[dict[str, Any]], status: str, error: str | None,
                    wall: float) -> None:
    failed = [r for r in rows if r.get("status") not in FINISHED]
    degraded = [r for r in rows if r.get("status") == "degraded"]
    write_json_atomically(store.out / "metadata.json", {
        "command": "campaign", "status": status, "error": error, "spec": str(store.spec.scenario),
        "campaign": store.spec.name, "runs": store.spec.runs, "finished": len(rows), "failed": len(failed),
        "failures": [{"count": n, "error": m} for n, m in failure_summary(rows)],
        "degraded": len(degraded),
        "degradations": [{"count": n, "reasons": m} for n, m in failure_summary(rows, "degraded")], "wall_time": wall})


def _task(spec: CampaignSpec, k: int, options: CampaignOptions, run_timeout: float) -> RunTask:
    return RunTask(k, spec.seed, str(spec.scenario), spec.draw(k), spec.stop_time, spec.settle_time, spec.metrics,
                   dict(spec.metric_options), options.keep_results, options.library, run_timeout,
                   options.reuse_instances)


def _result_of(future, task: RunTask) -> dict[str, Any]:
    """The row a future returned, or a failed row if its worker was lost."""
    try:
        return future.result()
    except Exception as error:  # noqa: BLE001 - a lost worker (killed, crashed) fails its run, not the campaign
        row = _row_template(task)
        row["error"] = f"worker lost: {type(error).__name__}: {error}"
        return row


DASK_SCRATCH = ".dask-scratch"  # the local cluster's spill folder, inside the campaign folder, removed after


def summary_plot(rows: list[dict], spec: CampaignSpec, path: Path, parameter: str | None = None,
                 units: dict[str, str] | None = None) -> Path | None:
    """The metric set's headline metric (if it has one) and the success rate against one numeric
    parameter (default: the spec's first sampled one)."""
    candidates = [k for k, law in spec.parameters.items() if law.kind in ("uniform", "normal", "lognormal", "sequence")]
    name = parameter or (candidates[0] if candidates else None)
    if name is None or not rows:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = np.array([float(r.get(PARAMETER_PREFIX + name, math.nan)) for r in rows])
    ok = np.array([r["status"] in FINISHED for r in rows])
    headline = spec.metrics.headline
    figure, axes = plt.subplots(2 if headline else 1, 1, figsize=(7, 5.5 if headline else 3.2), sharex=True,
                                squeeze=False)
    if headline:
        top = axes[0, 0]
        value = np.array([float(r.get(headline, math.nan)) for r in rows])
        top.plot(x[ok], value[ok], "o", label=f"completed ({ok.sum()})")
        if (~ok).any():
            top.plot(x[~ok], np.zeros((~ok).sum()), "x", color="red", label=f"failed ({(~ok).sum()}), drawn at 0")
        top.set_ylabel(spec.metrics.headline_label or headline)
        top.legend(fontsize=8)
    bottom = axes[-1, 0]
    edges = np.linspace(np.nanmin(x), np.nanmax(x), 6) if np.nanmax(x) > np.nanmin(x) else np.array([x[0] - 0.5, x[0] + 0.5])
    which = np.clip(np.digitize(x, edges) - 1, 0, len(edges) - 2)
    rates = [ok[which == b].mean() if (which == b).any() else np.nan for b in range(len(edges) - 1)]
    bottom.bar(0.5 * (edges[1:] + edges[:-1]), rates, width=0.9 * np.diff(edges))
    bottom.set_ylim(0, 1.05)
    bottom.set_ylabel("success rate [-]")
    unit = (units or {}).get(name)
    bottom.set_xlabel(f"{name} [{unit}]" if unit else f"{name} [-]" if unit == "" else name)
    figure.suptitle(f"campaign {spec.name}: {len(rows)} runs")
    figure.savefig(path, dpi=100)
    plt.close(figure)
    return path


def _fingerprint(spec: CampaignSpec) -> str:
    # without the number of runs: a campaign can be extended (run k's draw depends on the seed and k only)
    data = {"scenario": str(spec.scenario), "seed": spec.seed, "stop": spec.stop_time,
            "settle": spec.settle_time, "parameters": {k: asdict(v) for k, v in sorted(spec.parameters.items())},
            "metrics": spec.metrics.name, "metric_options": spec.metric_options}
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


def _recorded_fingerprint(record: Path) -> str | None:
    """The spec fingerprint a campaign folder records, or None if it records none."""
    if not record.exists():
        return None
    try:
        return json.loads(record.read_text()).get("spec_sha256") or ""
    except (OSError, ValueError):
        return ""
