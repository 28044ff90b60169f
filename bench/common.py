"""Helpers shared by the benchmark scripts (they print numbers; nothing here asserts timing)."""

from __future__ import annotations

import importlib.util
import os
import statistics
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
BUILD = REPO / "build"


def ensure_built(scenario: str = "paper_closed_loop") -> Path:
    """Build the FMUs and scenario archives if ``scenario``'s is missing; returns the build folder."""
    if not (BUILD / "scenarios" / f"{scenario}.ssp").exists():
        subprocess.run([sys.executable, "-m", "balloon_app", "build"], check=True, cwd=REPO)
    return BUILD


def reference_environment(worktree: Path, scratch: Path) -> dict:
    """The environment in which `python -m balloon_app` is the reference's."""
    return {**os.environ, "PYTHONPATH": f"{worktree / 'src'}{os.pathsep}{worktree}",
            "COSIM_BUILD_DIR": str(worktree / "build"), "COSIM_JIT_CACHE": str(scratch / "reference-jit")}


#: Packages a reference build's Mpc.fmu imports that this checkout no longer needs (93d5320's pythonfmu Mpc).
REFERENCE_REQUIREMENTS = {"daqp": "daqp==0.11.0", "threadpoolctl": "threadpoolctl>=3.1"}


@contextmanager
def reference_checkout(reference: str, scratch: Path) -> Iterator[Path]:
    """The reference commit in a detached git worktree under ``scratch``, its FMUs built by its own `cosim build`
    (in reference_environment), removed afterwards. Installs what its FMUs import if missing."""
    worktree = scratch / "reference"
    subprocess.run(["git", "worktree", "add", "--detach", "--quiet", str(worktree), reference], cwd=REPO, check=True)
    try:
        missing = [r for module, r in REFERENCE_REQUIREMENTS.items() if importlib.util.find_spec(module) is None]
        if missing:
            subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", *missing], check=True)
        subprocess.run([sys.executable, "-m", "balloon_app", "build"], cwd=worktree, check=True,
                       env=reference_environment(worktree, scratch), capture_output=True)
        yield worktree
    finally:
        subprocess.run(["git", "worktree", "remove", "--force", str(worktree)], cwd=REPO, check=False)


def timed(function, repeat: int = 5) -> list[float]:
    """Wall times [s] of ``repeat`` calls."""
    times = []
    for _ in range(repeat):
        started = time.perf_counter()
        function()
        times.append(time.perf_counter() - started)
    return times


def median(values) -> float:
    return statistics.median(values)


def quiet_libcosim() -> None:
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.WARNING)


def run_variants(scenario: str | Path, variants: dict[str, dict], stop_time: float | None = None,
                 steps: dict[str, dict[str, float]] | None = None, events: Path | None = None,
                 allow_failure: bool = False) -> dict:
    """Results (orchestrator.results.read_results) of ``scenario`` (a shipped scenario's name, or a TOML
    source's path) under each variant's overrides, by label.

    ``steps`` gives, per label, components' communication steps [s] other than the scenario's; ``events``
    an event file for every run. Each run goes to a folder of its own in a scratch folder removed
    afterwards; a run that does not complete ends the benchmark with its error (SystemExit), unless
    ``allow_failure``: then each label gives (results up to the failure, "completed" or the failure).
    """
    import tempfile
    from dataclasses import replace

    from orchestrator.results import read_results
    from orchestrator.run import RunOptions, load_scenario, run_scenario
    from orchestrator.timebase import seconds_to_ns

    from balloon_app.library import model_library

    built = ensure_built(scenario if isinstance(scenario, str) else "paper_closed_loop")
    archive = built / "scenarios" / f"{scenario}.ssp" if isinstance(scenario, str) else Path(scenario)
    runs = {}
    with tempfile.TemporaryDirectory(prefix="cosim-bench-") as scratch:
        for k, (label, overrides) in enumerate(variants.items()):
            loaded = load_scenario(archive, model_library(built))
            changed = (steps or {}).get(label, {})
            loaded = replace(loaded, components=[
                replace(c, step_ns=seconds_to_ns(changed[c.name])) if c.name in changed else c for c in loaded.components])
            out = Path(scratch) / f"run{k}"
            options = RunOptions(out=out, overrides=overrides, stop_time=stop_time, events=events)
            result = run_scenario(loaded, options, archive)
            if allow_failure:
                ending = "completed" if result.status == "completed" else f"{result.status}: {result.error}"
                runs[label] = (read_results(out), ending)
                continue
            if result.status != "completed":
                raise SystemExit(f"{scenario}, {label}: {result.status}: {result.error}")
            runs[label] = read_results(out)
    return runs


def robot_numbers(d) -> range:
    """1..n for the n robots of a run's results (its plant's tether{i}.tension columns)."""
    n = 0
    while f"plant.tether{n + 1}.tension" in d:
        n += 1
    return range(1, n + 1)


def tracking_row(d) -> dict[str, float]:
    """The paper's figures of one run: max and RMS payload error at 30-40 s [m], max swing rate there [rad/s],
    max robot acceleration [m/s2], min tether tension [N] (every robot)."""
    t, robots = d["time"], robot_numbers(d)
    window = (t >= 30.0) & (t <= 40.0)
    error = np.sqrt(sum((d[f"plant.payload.{a}"] - d[f"mpc.ref.{a}"]) ** 2 for a in "xyz"))
    return {
        "max_error": float(error[window].max()),
        "rms_error": float(np.sqrt(np.mean(error[window] ** 2))),
        "max_swing": float(max(np.abs(d[f"plant.payload.d{a}"][window]).max() for a in ("phi", "theta"))),
        "max_accel": float(max(np.abs(d[f"ugv{i}.applied_a{a}"]).max() for i in robots for a in "xy")),
        "min_tension": float(min(d[f"plant.tether{i}.tension"].min() for i in robots)),
    }
