"""The MPC's payload trajectories against a reference build of this project, on every shipped scenario that runs
Mpc.fmu, for ltv and nmpc: the largest payload position difference over the scenario's run [m], against
1e-6 m (ltv) and 1e-5 m (nmpc), and each build's median solve time (Mpc.fmu's solve_time over the samples).

    python bench/mpc_agreement.py [--reference COMMIT] [--scenarios NAME ...]

The default reference, 93d5320, is the last commit whose MPC numerics were numpy (its discretisation,
condensing, QP assembly and SQP loop; DAQP from the daqp package). It is checked out in a scratch git worktree,
its FMUs built there by its own `cosim build`, and every scenario run by its own `cosim` (its sources first on
the module path, its build folder, a compile cache of its own) with the same options as this checkout's. The
reference's Mpc.fmu imports daqp and threadpoolctl: installed if missing (bench/common.py).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from common import REPO, ensure_built, reference_checkout, reference_environment

REFERENCE = "93d5320"
#: The shipped scenarios with Mpc.fmu (the others are feed-forward or at rest).
SCENARIOS = ("paper_closed_loop", "paper_ground_start", "paper_wind", "paper_four_robots", "paper_six_robots",
             "mars_tracking")
TOLERANCE = {"ltv": 1e-6, "nmpc": 1e-5}  # [m]


def run(scenario: str, kind: str, out: Path, cwd: Path, env: dict) -> tuple[int, Path]:
    """`cosim run SCENARIO` with controller ``kind`` into ``out``; (exit code, out)."""
    done = subprocess.run([sys.executable, "-m", "balloon_app", "run", scenario, "--out", str(out), "--quiet",
                           "--set", f"mpc.controller.kind={kind}"], cwd=cwd, env=env, capture_output=True, text=True)
    if done.returncode not in (0, 3):
        raise SystemExit(f"{scenario} ({kind}) in {cwd}: exit {done.returncode}: {done.stderr.strip()[-400:]}")
    return done.returncode, out


def median_solve_time(run_folder: Path) -> float:
    """The median [s] of the solve times Mpc.fmu reported at its samples (mpc.solve_time, held between them)."""
    from orchestrator.results import read_results

    samples = np.unique(read_results(run_folder)["mpc.solve_time"])
    samples = samples[samples > 0]
    return float(np.median(samples)) if samples.size else float("nan")


def payload_difference(ours: Path, theirs: Path) -> float:
    """The largest distance [m] between the two runs' payload positions at the same times."""
    from orchestrator.results import read_results

    a, b = read_results(ours), read_results(theirs)
    if len(a["time"]) != len(b["time"]) or np.abs(a["time"] - b["time"]).max() > 1e-9:
        return float("inf")
    return float(np.sqrt(sum((a[f"plant.payload.{x}"] - b[f"plant.payload.{x}"]) ** 2 for x in "xyz")).max())


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reference", default=REFERENCE, help=f"the commit to agree with (default {REFERENCE})")
    parser.add_argument("--scenarios", nargs="+", default=list(SCENARIOS), choices=SCENARIOS)
    args = parser.parse_args()
    ensure_built()
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO, capture_output=True, text=True).stdout.strip()
    with tempfile.TemporaryDirectory() as folder, reference_checkout(args.reference, Path(folder)) as worktree:
        scratch = Path(folder)
        print(f"payload position, this checkout ({head}) against {args.reference}, largest difference over the run:")
        print(f"{'scenario':20s} {'kind':5s} {'difference [m]':>15s} {'bound [m]':>10s}  verdict   exit codes  "
              f"solve median ours / reference")
        failures = 0
        for scenario in args.scenarios:
            for kind in ("ltv", "nmpc"):
                ours = run(scenario, kind, scratch / "ours" / f"{scenario}-{kind}", REPO, dict(os.environ))
                theirs = run(scenario, kind, scratch / "theirs" / f"{scenario}-{kind}", worktree,
                             reference_environment(worktree, scratch))
                difference = payload_difference(ours[1], theirs[1])
                agrees = difference <= TOLERANCE[kind] and ours[0] == theirs[0]
                failures += not agrees
                ours_time, theirs_time = median_solve_time(ours[1]), median_solve_time(theirs[1])
                print(f"{scenario:20s} {kind:5s} {difference:15.2e} {TOLERANCE[kind]:10.0e}  "
                      f"{'agrees' if agrees else 'DIFFERS':8s}  {ours[0]} / {theirs[0]}       "
                      f"{ours_time * 1e3:5.1f} / {theirs_time * 1e3:5.1f} ms ({theirs_time / ours_time:.2f} x)")
        print(f"{failures} of {2 * len(args.scenarios)} runs differ")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
