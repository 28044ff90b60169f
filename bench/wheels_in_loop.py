"""Ugv.fmu's two drives in the paper's task: the paper's kinematic model against its chain down to the wheels.

`paper_closed_loop` (40 s) with every robot kinematic, or with ``drive = "wheels"`` (wheel-speed references
every 50 ms, PI loops, motor lag, slip; cosim.wheels) at slips of 0, 2 % and 5 %, the MPC fed either the
robots' reports (their odometry: the shipped connections) or their true pose (as from motion capture).
Printed per run: how it ended, the largest payload error and swing rate at 30-40 s, the largest gap
between a robot's odometry and its true position.

    python bench/wheels_in_loop.py
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

from common import REPO, ensure_built  # noqa: E402

ROBOTS = (1, 2, 3)
VARIANTS = [("kinematic", 0.0, "reports"), ("wheels", 0.0, "reports"), ("wheels", 0.02, "reports"),
            ("wheels", 0.05, "reports"), ("wheels", 0.02, "true pose"), ("wheels", 0.05, "true pose")]


def run_variant(scratch: Path, drive: str, slip: float, feedback: str):
    from balloon_app.library import model_library
    from orchestrator.results import read_results
    from orchestrator.run import RunOptions, load_scenario, run_scenario

    text = (REPO / "balloon_app" / "scenarios" / "paper_closed_loop.toml").read_text()
    if feedback == "true pose":
        odometry = 'match = "ugv{i}.* -> mpc.ugv{i}.*"'  # the shipped template: the robots' reports
        if odometry not in text:
            raise AssertionError(f"{odometry} is not in the paper's scenario: the true-pose variant would not differ")
        text = text.replace(odometry, 'match = "ugv{i}.true_* -> mpc.ugv{i}.*"')
    source = scratch / f"{drive}_{slip}_{feedback.replace(' ', '_')}.toml"
    source.write_text(text)
    overrides = {f"ugv{i}.{k}": v for i in ROBOTS for k, v in (("drive", drive), ("slip", slip))}
    out = scratch / source.stem
    result = run_scenario(load_scenario(source, model_library()), RunOptions(out=out, overrides=overrides), source)
    return result, read_results(out) if (out / "results.csv").exists() else None


def main() -> int:
    ensure_built()
    print("| drive | slip | MPC fed | run | max error 30-40 s [mm] | max swing rate 30-40 s [rad/s] | "
          "largest odometry gap [mm] |")
    print("|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory(prefix="cosim-wheels-") as scratch:
        for drive, slip, feedback in VARIANTS:
            result, d = run_variant(Path(scratch), drive, slip, feedback)
            status = "completed" if result.status == "completed" else f"failed at {result.stopped_at:.1f} s"
            t = d["time"]
            window = (t >= 30.0) & (t <= 40.0)
            error = np.sqrt(sum((d[f"plant.payload.{a}"] - d[f"mpc.ref.{a}"]) ** 2 for a in "xyz"))
            gap = max(np.hypot(d[f"ugv{i}.x"] - d[f"ugv{i}.true_x"], d[f"ugv{i}.y"] - d[f"ugv{i}.true_y"]).max()
                      for i in ROBOTS)
            figures = (f"{1e3 * error[window].max():.1f} | "
                       f"{max(np.abs(d[f'plant.payload.d{a}'][window]).max() for a in ('phi', 'theta')):.4f}"
                       if window.any() else "- | -")
            print(f"| {drive} | {slip:g} | {feedback} | {status} | {figures} | {1e3 * gap:.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
