"""``cosim validate-model``: replay a measured UGV motion into the plant and compare the payload.

As in the paper's validation (section "Experiments"): the measured UGV velocities are
low-pass filtered (zero-phase Butterworth, ``cutoff`` [Hz]) and replayed through Profile.fmu
(table of velocities, linear: its slope is the filtered acceleration) into three Ugv.fmu and
BalloonPlant.fmu, which start at rest at the measured first positions. The simulated payload
position is compared with the measured one per axis (RMS and maximum error) and drawn over
it. With ``fit`` names (plant parameters such as balloon.drag_coefficient), those are fitted by
nonlinear least squares (scipy.optimize.least_squares, one co-simulation per evaluation)
against the measured payload passed through the same zero-phase filter: for a linear
system the response to filtered inputs is the filtered response, so the filter that keeps
the measurement noise out of the replay biases nothing (fitting the raw payload to the
response of filtered motion put a drag coefficient of 0.6 at 0.582, five of its standard
deviations off). The filtered residuals are correlated over the filter's memory (L =
rate / cutoff samples), so the uncertainty is the Newey-West (HAC) sandwich over each
axis's residual series with Bartlett weights up to L lags:
cov = (J'J)^-1 [sum_l w_l sum_t g_t g_{t+l}'] (J'J)^-1, g_t = J_t' r_t. It is conservative where
the residuals are mostly model error that the fitted parameters cannot explain (measured on
synthetic logs: the errors' RMS is an eighth of the reported sigma; docs/validation.md).

The log (CSV, '#' lines are comments; docs/validation.md): time [s]; ugv1.x, ugv1.y, ...,
ugv3.y [m]; optional ugv{i}.vx, ugv{i}.vy [m/s] (else the positions are differentiated);
payload.x, payload.y, payload.z [m].
"""

from __future__ import annotations

import contextlib
import csv
import math
import re
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from orchestrator.errors import ScenarioError
from orchestrator.interrupts import InterruptFlag
from orchestrator.outputs import prepare_output
from orchestrator.results import read_results
from orchestrator.recording import recorded_command, write_json_atomically
from orchestrator.run import RunOptions, run_scenario
from orchestrator.scenario import Component, Connection, Endpoint, Scenario
from orchestrator.timebase import seconds_to_ns

from cosim.errors import ParameterError
from cosim.parameters import N_UGV, check_robot_count

from .variants import COUNT_NAME, MISSING_FMU_HINT, robot_count_fmu
from cosim.robot_layout import robot_name

AXES = "xyz"
REPLAY_A_MAX = 10.0  # [m/s^2]: the replayed UGVs must not saturate what was measured


@dataclass
class MeasuredLog:
    """A measured log: times [s], robot positions and velocities, measured payload positions."""
    time: np.ndarray  # (K,)
    ugv_xy: np.ndarray  # (K, N robots, 2)
    ugv_velocity: np.ndarray | None  # (K, N robots, 2) or None
    payload: np.ndarray  # (K, 3)
    comments: list[str] = field(default_factory=list)


def read_log(path: Path) -> MeasuredLog:
    """Read and check a log; ScenarioError lists every problem."""
    path = Path(path)
    try:
        lines = path.read_text().splitlines()
    except OSError as error:
        raise ScenarioError(f"{path}: cannot read: {error.strerror}") from None
    comments = [line for line in lines if line.startswith("#")]
    rows = list(csv.reader(line for line in lines if line.strip() and not line.startswith("#")))
    if not rows:
        raise ScenarioError(f"{path}: no header row")
    header = [name.strip() for name in rows[0]]
    robots = log_robot_count(path, header)
    positions = [f"{robot_name(i)}.{a}" for i in range(1, robots + 1) for a in "xy"]
    required = ["time", *positions, "payload.x", "payload.y", "payload.z"]
    problems = [f"missing column {name!r}" for name in required if name not in header]
    data = []
    for number, row in enumerate(rows[1:], start=2):
        values, bad = _numbers(row, header)
        if bad:
            problems.append(f"data row {number}: {bad}")
        else:
            data.append(values)
        if len(row) != len(header):
            problems.append(f"data row {number}: {len(row)} values for {len(header)} columns")
        if len(problems) > 10:
            break
    if len(data) < 10:
        problems.append(f"{len(data)} data rows: at least 10 needed")
    if problems:
        raise ScenarioError(f"{path}: " + "; ".join(problems))
    table = np.array(data)
    column = {name: table[:, k] for k, name in enumerate(header)}
    if not np.all(np.diff(column["time"]) > 0):
        raise ScenarioError(f"{path}: time must increase strictly from row to row")
    velocities = [f"{robot_name(i)}.{a}" for i in range(1, robots + 1) for a in ("vx", "vy")]
    return MeasuredLog(
        column["time"] - column["time"][0],
        np.stack([column[n] for n in positions], axis=1).reshape(-1, robots, 2),
        (np.stack([column[n] for n in velocities], axis=1).reshape(-1, robots, 2)
         if all(n in column for n in velocities) else None),
        np.stack([column[f"payload.{a}"] for a in AXES], axis=1),
        comments,
    )


def log_robot_count(path: Path, header: list[str]) -> int:
    """How many robots a log's columns name (ugv1 .. ugvN; at least the paper's three, whose missing columns
    read_log lists); ScenarioError for a count no build makes."""
    numbered = {int(m.group(1)) for name in header for m in [re.fullmatch(r"ugv(\d+)\.\w+", name)] if m}
    robots = max(numbered | {N_UGV})
    try:
        check_robot_count(robots)
    except ParameterError as error:
        raise ScenarioError(f"{path}: columns for {robots} robots: {error}") from None
    return robots


def _numbers(row: list[str], header: list[str]) -> tuple[list[float], str]:
    """The row's values, or why not: the first cell that is not a finite number, by column name."""
    values = []
    for k, cell in enumerate(row):
        name = header[k] if k < len(header) else f"column {k + 1}"
        try:
            value = float(cell)
        except ValueError:
            return [], f"{name} = {cell.strip()!r} is not a number"
        if not math.isfinite(value):
            return [], f"{name} = {cell.strip()} is not a finite number"
        values.append(value)
    return values, ""


@dataclass(frozen=True)
class ReplayFilter:
    """The zero-phase low-pass filter of a log: 2nd-order Butterworth at ``cutoff`` [Hz], run forwards and back."""

    cutoff: float
    rate: float  # [Hz]: the log's sample rate

    @classmethod
    def of(cls, log: MeasuredLog, cutoff: float) -> ReplayFilter:
        """The filter for ``log`` (ScenarioError for a cutoff outside (0, rate / 2))."""
        rate = 1.0 / float(np.median(np.diff(log.time)))
        if not 0 < cutoff < 0.5 * rate:
            raise ScenarioError(f"--cutoff {cutoff:g} Hz: must be between 0 and half the log's sample rate "
                                f"({0.5 * rate:g} Hz)")
        return cls(cutoff, rate)

    def __call__(self, values: np.ndarray) -> np.ndarray:
        """``values`` (K, ...) filtered along the time axis."""
        from scipy.signal import butter, filtfilt

        b, a = butter(2, self.cutoff / (0.5 * self.rate))
        return filtfilt(b, a, values, axis=0)

    @property
    def memory(self) -> int:
        """Samples over which the filter correlates what it passes: rate / cutoff."""
        return int(math.ceil(self.rate / self.cutoff))


def replay_velocities(log: MeasuredLog, cutoff: float, source: str = "positions") -> np.ndarray:
    """Filtered UGV velocities (K, N robots, 2) [m/s] to replay (``ReplayFilter``).

    ``positions``: the derivative of the zero-phase filtered measured positions, so that the
    replayed UGVs follow the measured positions without drift; ``velocities``: the filtered
    measured velocities (the paper's way; their noise integrates into a position drift).
    """
    smooth = ReplayFilter.of(log, cutoff)
    if source == "velocities":
        if log.ugv_velocity is None:
            raise ScenarioError("--replay velocities: the log has no ugv{i}.vx, ugv{i}.vy columns")
        return smooth(log.ugv_velocity)
    if source != "positions":
        raise ScenarioError(f"--replay {source!r}: allowed: positions, velocities")
    return np.gradient(smooth(log.ugv_xy), log.time, axis=0)


def replay_scenario(log: MeasuredLog, velocities: np.ndarray, fmu_dir: Path, plant: dict[str, Any],
                    step: float) -> Scenario:
    """The replay: Profile.fmu (velocity table) -> one Ugv.fmu per robot -> BalloonPlant.fmu."""
    table = velocities.reshape(len(log.time), -1).copy()
    table[0] = 0.0  # the UGVs start at rest
    rows = "; ".join(f"{t:.6f} " + " ".join(f"{v:.6g}" for v in row) for t, row in zip(log.time, table))
    fmu_dir = Path(fmu_dir).resolve()
    robots = log.ugv_xy.shape[1]
    connections = []
    for i in range(1, robots + 1):
        robot = robot_name(i)
        pairs = [(f"profile.{robot}.{a}", f"{robot}.{a}") for a in ("ax", "ay", "alpha")]
        pairs += [(f"{robot}.{a}", f"plant.{robot}.{a}") for a in ("x", "y", "vx", "vy")]
        pairs += [(f"{robot}.applied_{a}", f"plant.{robot}.{a}") for a in ("ax", "ay")]
        connections += [Connection(Endpoint(*a.split(".", 1)), Endpoint(*b.split(".", 1))) for a, b in pairs]
    components = [Component("plant", robot_fmu(fmu_dir, "BalloonPlant.fmu", robots), parameters=dict(plant))]
    components += [Component(robot_name(i), fmu_dir / "Ugv.fmu",
                             parameters={"x0": float(log.ugv_xy[0, i - 1, 0]), "y0": float(log.ugv_xy[0, i - 1, 1]),
                                         "a_max": REPLAY_A_MAX})
                   for i in range(1, robots + 1)]
    components.append(Component("profile", robot_fmu(fmu_dir, "Profile.fmu", robots),
                                parameters={"mode": "table", "table.quantity": "velocity", "table": rows}))
    return Scenario(name="replay", components=tuple(components), connections=tuple(connections),
                    base_step_ns=seconds_to_ns(step), stop_ns=seconds_to_ns(float(log.time[-1])))


def simulate_payload(log: MeasuredLog, velocities: np.ndarray, fmu_dir: Path, plant: dict[str, Any], step: float,
                     keep: Path | None = None, interrupt: InterruptFlag | None = None) -> np.ndarray:
    """Simulated payload positions at the log's times (K, 3)."""
    with tempfile.TemporaryDirectory(prefix="cosim-replay-") if keep is None else contextlib.nullcontext(keep) as work:
        folder = Path(work)
        folder.mkdir(parents=True, exist_ok=True)
        scenario = replay_scenario(log, velocities, fmu_dir, plant, step)
        result = run_scenario(scenario, RunOptions(out=folder / "results", record_every=1, overwrite=True,
                                                   interrupt=interrupt or InterruptFlag()))
        if result.status != "completed":
            raise ScenarioError(f"the replay failed at t = {result.stopped_at:g} s: {result.error}")
        d = read_results(folder / "results")
    return np.column_stack([np.interp(log.time, d["time"], d[f"plant.payload.{a}"]) for a in AXES])


def error_table(measured: np.ndarray, simulated: np.ndarray) -> dict[str, dict[str, float]]:
    """Per axis: RMS and maximum of simulated - measured [m]."""
    e = simulated - measured
    return {a: {"rms_m": float(np.sqrt(np.mean(e[:, k] ** 2))), "max_m": float(np.abs(e[:, k]).max())}
            for k, a in enumerate(AXES)}


@dataclass
class FitResult:
    """A least-squares fit: values, 1-sigma uncertainties, replays used, errors after it."""
    values: dict[str, float]
    std: dict[str, float]
    evaluations: int
    rms_m: float


def fit_parameters(log: MeasuredLog, velocities: np.ndarray, fmu_dir: Path, plant: dict[str, Any], names: list[str],
                   initial: dict[str, float], step: float, smooth: ReplayFilter,
                   interrupt: InterruptFlag | None = None) -> FitResult:
    """Least-squares fit of plant parameters ``names`` from ``initial`` against the measured payload filtered by
    ``smooth``, the replay's filter, with HAC uncertainties (see the module docstring)."""
    from scipy.optimize import least_squares

    x0 = np.array([initial[n] for n in names], dtype=float)
    target = smooth(log.payload)
    count = {"n": 0}

    def residual(x: np.ndarray) -> np.ndarray:
        count["n"] += 1
        values = {**plant, **dict(zip(names, x.tolist()))}
        return (simulate_payload(log, velocities, fmu_dir, values, step, interrupt=interrupt) - target).ravel()

    solution = least_squares(residual, x0, x_scale=np.abs(x0) + 1e-12, diff_step=1e-3, bounds=(0.0, np.inf), max_nfev=40)
    try:
        std = np.sqrt(np.diag(hac_covariance(solution.jac, solution.fun, len(AXES), smooth.memory)))
    except np.linalg.LinAlgError:
        std = np.full(len(names), math.inf)
    return FitResult(dict(zip(names, solution.x.tolist())), dict(zip(names, std.tolist())), count["n"],
                     float(np.sqrt(np.mean(solution.fun**2))))


def hac_covariance(jacobian: np.ndarray, residuals: np.ndarray, series: int, lags: int) -> np.ndarray:
    """Newey-West covariance (p, p) of least-squares parameters whose residuals interleave ``series`` time series
    (row k * series + s: sample k of series s), each correlated over up to ``lags`` samples (Bartlett weights)."""
    bread = np.linalg.inv(jacobian.T @ jacobian)
    meat = np.zeros_like(bread)
    for s in range(series):
        scores = jacobian[s::series] * residuals[s::series, None]  # g_t = J_t' r_t, (K, p)
        meat += scores.T @ scores
        for lag in range(1, min(lags, len(scores) - 1) + 1):
            weight = 1.0 - lag / (lags + 1.0)
            product = scores[lag:].T @ scores[:-lag]
            meat += weight * (product + product.T)
    return bread @ meat @ bread


def overlay_plot(path: Path, log: MeasuredLog, curves: dict[str, np.ndarray], title: str) -> Path:
    """Measured and simulated payload position per axis (the style of the paper's validation figure), and a
    panel of the residuals, simulated - measured, per axis and curve."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(4, 1, figsize=(7, 8.5), sharex=True)
    for k, (axis, ax) in enumerate(zip(AXES, axes)):
        ax.plot(log.time, log.payload[:, k], ".", markersize=2, color="0.4", label="measured")
        for label, values in curves.items():
            ax.plot(log.time, values[:, k], label=label)
        ax.set_ylabel(f"payload {axis} [m]")
    styles = ("-", "--", ":")
    for label, values in curves.items():
        for k, axis in enumerate(AXES):
            axes[3].plot(log.time, 1e3 * (values[:, k] - log.payload[:, k]), linestyle=styles[k], linewidth=0.9,
                         label=f"{axis}, {label}")
    axes[3].axhline(0.0, color="k", linewidth=0.6)
    axes[3].set_ylabel("residual [mm]\nsimulated - measured")
    for ax in axes:
        ax.grid(True, alpha=0.4)
    axes[0].legend(fontsize=8)
    axes[3].legend(fontsize=7, ncol=2)
    axes[-1].set_xlabel("time [s]")
    figure.suptitle(title, fontsize=10)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


#: What `cosim validate-model` writes into its folder.
VALIDATION_FILES = ("validation.json", "validation.png", "metadata.json", "replay")


def validate_model(log_path: Path, out: Path, fmu_dir: Path, fit: list[str] | None = None,
                   plant: dict[str, Any] | None = None, cutoff: float = 0.5, step: float = 0.05,
                   replay: str = "positions", overwrite: bool = False, interrupt: InterruptFlag | None = None) -> dict:
    """Replay, compare, optionally fit; writes out/validation.json, out/validation.png and out/metadata.json.

    ScenarioError before anything runs (bad log, parameter or folder); an
    interrupt raises Interrupted after metadata.json records it.
    """
    interrupt = interrupt or InterruptFlag()
    log = read_log(log_path)
    plant = dict(plant or {})
    starts = plant_start_values(robot_fmu(Path(fmu_dir), "BalloonPlant.fmu", log.ugv_xy.shape[1]))
    for name in fit or []:
        if not isinstance(starts.get(name), float):
            real = sorted(k for k, v in starts.items() if isinstance(v, float))
            raise ScenarioError(f"--fit {name}: not a Real parameter of BalloonPlant.fmu (those are: {', '.join(real)})")
    velocities = replay_velocities(log, cutoff, replay)
    out = prepare_output(Path(out), VALIDATION_FILES, overwrite)
    record = {"command": "validate-model", "log": str(Path(log_path).resolve())}
    with recorded_command(out / "metadata.json", record):
        report = _compare(log, log_path, velocities, Path(fmu_dir), plant, fit or [], starts, cutoff, step, replay, out,
                          interrupt)
    return report


def _compare(log: MeasuredLog, log_path: Path, velocities: np.ndarray, fmu_dir: Path, plant: dict[str, Any],
             fit: list[str], starts: dict[str, Any], cutoff: float, step: float, replay: str, out: Path,
             interrupt: InterruptFlag) -> dict:
    nominal = simulate_payload(log, velocities, fmu_dir, plant, step, keep=out / "replay", interrupt=interrupt)
    report: dict[str, Any] = {"log": str(log_path), "synthetic": any("SYNTHETIC" in c for c in log.comments),
                              "robots": log.ugv_xy.shape[1],
                              "samples": len(log.time), "cutoff_hz": cutoff, "replay": replay, "plant_parameters": plant,
                              "errors": error_table(log.payload, nominal)}
    curves = {"simulated": nominal}
    if fit:
        initial = {n: float(plant.get(n, starts[n])) for n in fit}
        result = fit_parameters(log, velocities, fmu_dir, plant, fit, initial, step, ReplayFilter.of(log, cutoff),
                                interrupt)
        fitted = simulate_payload(log, velocities, fmu_dir, {**plant, **result.values}, step, interrupt=interrupt)
        report["fit"] = {"values": result.values, "std": result.std, "evaluations": result.evaluations,
                         "errors": error_table(log.payload, fitted)}
        curves["simulated, fitted"] = fitted
    title = f"{Path(log_path).name}{' (SYNTHETIC log)' if report['synthetic'] else ''}: payload, measured and simulated"
    report["plot"] = str(overlay_plot(out / "validation.png", log, curves, title))
    write_json_atomically(out / "validation.json", report)
    return report


def robot_fmu(fmu_dir: Path, name: str, robots: int) -> Path:
    """FMU file ``name`` built for ``robots`` robots, from ``fmu_dir`` or built there on first use
    (balloon_app.variants)."""
    return robot_count_fmu(Path(fmu_dir), name, {COUNT_NAME: robots}, (Path(fmu_dir),)) or Path(fmu_dir) / name


def plant_start_values(fmu: Path) -> dict[str, Any]:
    """The parameters of the plant FMU and their start values, from its modelDescription.xml."""
    from fmpy import read_model_description

    if not fmu.exists():
        raise ScenarioError(f"{fmu} not found: {MISSING_FMU_HINT} or give --fmu-dir")
    values: dict[str, Any] = {}
    for variable in read_model_description(str(fmu)).modelVariables:
        if variable.causality == "parameter":
            values[variable.name] = float(variable.start) if variable.type == "Real" else variable.start
    return values
