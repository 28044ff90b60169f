"""The native Mpc.fmu against the pythonfmu Mpc.fmu it replaced, measured in one run:

1. the paper's 40 s closed loop through the `cosim` command (`python -m balloon_app run`), process start
   included, as a real-time factor (ltv and nmpc; the median of --runs runs after the first);
2. the first run after the build (the caches of unpacked archives and of compiled code as the build left
   them) against that median;
3. Mpc.fmu's solve_time at its samples whose status is ok: the medians of ltv and of nmpc (iterated to
   convergence, the default), pooled over the --runs runs of each (one run's 40 samples give a noisy median);
4. the wind campaign (scenarios/campaigns/wind_robustness.toml's distributions, --campaign-runs runs)
   through `cosim campaign` with one worker per core: runs per core-hour, from the command's wall time (the
   start of its local cluster included) times the workers.

The pythonfmu peer is the reference commit (default 93d5320, the last whose Mpc.fmu was a pythonfmu FMU with
the MPC's numerics in numpy and the controller in Python), checked out in a scratch worktree, built by its own
`cosim build` and run by its own `cosim` (bench/common.py); this checkout is built here by its `cosim build`
into the scratch folder. Both run as a user's would: their sources compiled to bytecode first (as an
installation does), each with a build folder and caches of its own; their paper runs alternate (measure).
Numbers only; the issue's goals are printed beside them.

    python bench/native_mpc_speed.py [--runs N] [--campaign-runs N] [--reference COMMIT]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import REPO, ensure_built, median, reference_checkout, reference_environment  # noqa: E402

REFERENCE = "93d5320"
WIND_CAMPAIGN = Path("balloon_app") / "scenarios" / "campaigns" / "wind_robustness.toml"
STOP_TIME = 40.0  # [s], the paper's run
#: The issue's goals, printed beside the measurements.
GOALS = {"real_time_factor": 100.0, "solve_ratio": 3.0, "runs_per_core_hour": 10_000.0}


@dataclass
class Side:
    """One build under test: its checkout, the environment its `cosim` runs in, a scratch folder of its own."""

    label: str
    checkout: Path
    environment: dict[str, str]
    scratch: Path

    def cosim(self, *arguments: str) -> tuple[float, subprocess.CompletedProcess]:
        """(wall seconds, the finished process) of ``python -m balloon_app ARGUMENTS``."""
        started = time.perf_counter()
        done = subprocess.run([sys.executable, "-m", "balloon_app", *arguments], cwd=self.checkout,
                              env=self.environment, capture_output=True, text=True)
        return time.perf_counter() - started, done


def user_environment(base: dict[str, str], scratch: Path) -> dict[str, str]:
    """``base`` with the bytecode cache on, a cache of unpacked archives in ``scratch``, and the compile cache
    ``base`` names (the one its build filled, as a user's run has it) or else one in ``scratch``."""
    env = {k: v for k, v in base.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env.setdefault("COSIM_JIT_CACHE", str(scratch / "jit-cache"))
    env["COSIM_CACHE_DIR"] = str(scratch / "archives")
    return env


def paper_run(side: Side, kind: str, name: str) -> tuple[float, Path]:
    """(wall seconds, results folder) of `cosim run paper_closed_loop` with controller ``kind``."""
    out = side.scratch / "runs" / name
    wall, done = side.cosim("run", "paper_closed_loop", "--out", str(out), "--overwrite", "--quiet",
                            "--set", f"mpc.controller.kind={kind}")
    if done.returncode != 0:
        raise SystemExit(f"{side.label}, {kind}: cosim run exited {done.returncode}: {done.stderr.strip()[-400:]}")
    return wall, out


def ok_solve_times(run_folder: Path) -> np.ndarray:
    """Mpc.fmu's solve_time [s] at its samples (the rows where it changes: it is held between them) whose status
    is ok (0)."""
    from orchestrator.results import read_results

    d = read_results(run_folder)
    solve, status = d["mpc.solve_time"], d["mpc.status"]
    sample = np.flatnonzero(np.diff(solve, prepend=np.nan) != 0)
    return solve[sample[(solve[sample] > 0) & (status[sample] == 0)]]


def campaign_spec(side: Side, runs: int) -> Path:
    """The side's own wind campaign spec with ``runs`` runs."""
    spec = tomllib.loads((side.checkout / WIND_CAMPAIGN).read_text())
    lines = [f'name = "{spec["name"]}"', f'scenario = "{spec["scenario"]}"', f"runs = {runs}",
             f"seed = {spec['seed']}", f"settle_time = {spec['settle_time']}", "", "[parameters]"]
    lines += [f'"{name}" = {{ {", ".join(f"{k} = {json.dumps(v)}" for k, v in law.items())} }}'
              for name, law in spec["parameters"].items()]
    path = side.scratch / "wind_campaign.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def campaign_rate(side: Side, runs: int, workers: int) -> dict[str, float]:
    """Runs per core-hour, failed and degraded runs of the wind campaign through `cosim campaign`."""
    out = side.scratch / "campaign"
    wall, done = side.cosim("campaign", str(campaign_spec(side, runs)), "--out", str(out), "--quiet",
                            "--workers", str(workers))
    if done.returncode not in (0, 1, 3):  # 1: a run failed, 3: one did not do its task (both counted)
        raise SystemExit(f"{side.label}: cosim campaign exited {done.returncode}: {done.stderr.strip()[-400:]}")
    record = json.loads((out / "metadata.json").read_text())
    return {"runs_per_core_hour": runs * 3600.0 / (wall * workers), "failed": record["failed"],
            "degraded": record["degraded"]}


def compile_bytecode(side: Side) -> None:
    """Python's bytecode of the side's sources, as an installation compiles it (so that no first run pays it)."""
    folders = [str(side.checkout / name) for name in ("src", "orchestrator", "balloon_app", "fmus")]
    subprocess.run([sys.executable, "-m", "compileall", "-q", *folders], check=True, capture_output=True,
                   env=side.environment)


def measure(sides: list[Side], runs: int, campaign_runs: int, workers: int) -> list[dict[str, float]]:
    """Every number of the module docstring for each side; the sides' paper runs alternate (A B A B ...), so that
    a change of the machine's speed during the bench (a shared host's) falls on both alike."""
    results: list[dict[str, float]] = []
    for side in sides:
        compile_bytecode(side)
        results.append({"first_run_s": paper_run(side, "ltv", "first")[0]})
    for kind in ("ltv", "nmpc"):
        measured: list[list[tuple[float, Path]]] = [[] for _ in sides]
        for k in range(runs):
            for side, runs_of_side in zip(sides, measured):
                runs_of_side.append(paper_run(side, kind, f"{kind}_{k}"))
        for result, runs_of_side in zip(results, measured):
            result[f"{kind}_wall_s"] = median([wall for wall, _ in runs_of_side])
            pooled = np.concatenate([ok_solve_times(folder) for _, folder in runs_of_side])
            result[f"{kind}_solve_s"] = float(np.median(pooled))
    for side, result in zip(sides, results):
        result.update(campaign_rate(side, campaign_runs, workers))
    return results


def report(native: dict, python: dict, runs: int, campaign_runs: int, workers: int, reference: str) -> None:
    """The table: native, pythonfmu, their ratio (the factor the native build is faster by) and the goal."""
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO, capture_output=True, text=True).stdout
    print(f"native Mpc.fmu at {head.strip()} against the pythonfmu Mpc.fmu of {reference}, {os.cpu_count()} cores:")
    print(f"{'':52s} {'native':>9s} {'pythonfmu':>9s} {'ratio':>6s}   goal")

    def row(label: str, ours: float, theirs: float, ratio: float | None, goal: str, digits: int = 1) -> None:
        shown = "" if ratio is None else f"{ratio:6.1f}"
        print(f"{label:52s} {ours:9.{digits}f} {theirs:9.{digits}f} {shown:>6s}   {goal}")

    for kind in ("ltv", "nmpc"):
        ours, theirs = STOP_TIME / native[f"{kind}_wall_s"], STOP_TIME / python[f"{kind}_wall_s"]
        goal = f">= {GOALS['real_time_factor']:.0f} x" if kind == "ltv" else ""
        row(f"cosim run paper_closed_loop, {kind}: x real time", ours, theirs, ours / theirs, goal)
    row("  its wall time [s], ltv (median of {runs})".format(runs=runs), native["ltv_wall_s"], python["ltv_wall_s"],
        None, "", 2)
    row("first run after the build [s], ltv", native["first_run_s"], python["first_run_s"],
        python["first_run_s"] / native["first_run_s"], "as fast as later runs", 2)
    for kind in ("ltv", "nmpc"):
        ours, theirs = 1e3 * native[f"{kind}_solve_s"], 1e3 * python[f"{kind}_solve_s"]
        row(f"solve time median [ms], {kind} (ok samples of {runs} runs)", ours, theirs, theirs / ours,
            f">= {GOALS['solve_ratio']:.0f} x faster", 2)
    ours, theirs = native["runs_per_core_hour"], python["runs_per_core_hour"]
    row(f"wind campaign, {campaign_runs} runs, {workers} workers: runs per core-hour", ours, theirs, ours / theirs,
        f">= {GOALS['runs_per_core_hour']:.0f}", 0)
    for what in ("failed", "degraded"):
        row(f"  {what} runs", native[what], python[what], None, "", 0)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5, help="runs per controller after the first (median)")
    parser.add_argument("--campaign-runs", type=int, default=96, help="runs of the wind campaign per side")
    parser.add_argument("--reference", default=REFERENCE, help=f"the pythonfmu build's commit (default {REFERENCE})")
    args = parser.parse_args()
    ensure_built()
    workers = os.cpu_count() or 1
    with tempfile.TemporaryDirectory(prefix="cosim-bench-") as folder, \
            reference_checkout(args.reference, Path(folder)) as worktree:
        scratch = Path(folder)
        native = Side("native", REPO, {**user_environment(dict(os.environ), scratch / "native"),
                                       "COSIM_BUILD_DIR": str(scratch / "native" / "build")}, scratch / "native")
        _, built = native.cosim("build")  # this checkout's `cosim build`, in the side's own folders and caches
        if built.returncode != 0:
            raise SystemExit(f"cosim build exited {built.returncode}: {built.stderr.strip()[-400:]}")
        sides = [native,
                 Side("pythonfmu", worktree, user_environment(reference_environment(worktree, scratch),
                                                              scratch / "pythonfmu"), scratch / "pythonfmu")]
        native, python = measure(sides, args.runs, args.campaign_runs, workers)
        report(native, python, args.runs, args.campaign_runs, workers, args.reference)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
