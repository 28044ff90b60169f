"""nmpc at its default iterations against nmpc iterated to convergence, in the paper's closed loop.

Both run `paper_closed_loop` (40 s, the MPC every 1 s): the default, iterated to convergence
(``mpc.max_iterations`` = 60, ``defect_tolerance`` = 1e-8: stopping once the largest shooting gap is below it),
and the former default of 3 iterations with a gap tolerance of 1e-6.
Printed: the tracking metrics of each, the largest difference between their payload trajectories, and the
controller's computation time per sample (median and worst).

    python bench/nmpc_convergence.py
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

from common import REPO, ensure_built  # noqa: E402

VARIANTS = {
    "nmpc, 3 iterations, gap < 1e-6 (the former default)": {"mpc.mpc.max_iterations": 3, "mpc.mpc.defect_tolerance": 1e-6},
    "nmpc, to convergence: <= 60 iterations, gap < 1e-8 (default)": {},
}


def main() -> int:
    ensure_built()
    from balloon_app.metrics import TRACKING_OPTIONS, tracking_metrics
    from orchestrator.results import read_results
    from orchestrator.run import RunOptions, run

    archive = REPO / "build" / "scenarios" / "paper_closed_loop.ssp"
    runs = {}
    with tempfile.TemporaryDirectory(prefix="cosim-nmpc-") as scratch:
        for k, (label, overrides) in enumerate(VARIANTS.items()):
            out = Path(scratch) / f"run{k}"
            result = run(archive, RunOptions(out=out, overrides={"mpc.controller.kind": "nmpc", **overrides}))
            if result.status != "completed":
                print(f"{label}: {result.status}: {result.error}")
                return 1
            runs[label] = read_results(out)
    print("| variant | max error 30-40 s [mm] | RMS error [mm] | max swing 30-40 s [rad/s] | "
          "solve median [s] | solve worst [s] |")
    print("|---|---|---|---|---|---|")
    for label, d in runs.items():
        m = tracking_metrics(d, TRACKING_OPTIONS, 30.0)
        print(f"| {label} | {1e3 * m['tracking_max_settled_m']:.2f} | {1e3 * m['tracking_rms_m']:.2f} | "
              f"{m['swing_max_settled_rad_s']:.4f} | {m['solve_time_median_s']:.3f} | {m['solve_time_max_s']:.3f} |")
    a, b = runs.values()
    difference = np.sqrt(sum((a[f"plant.payload.{x}"] - b[f"plant.payload.{x}"]) ** 2 for x in "xyz"))
    print(f"\npayload trajectories, 3 iterations against converged: max difference {1e3 * difference.max():.2f} mm, "
          f"RMS {1e3 * np.sqrt(np.mean(difference**2)):.2f} mm")
    return 0


if __name__ == "__main__":
    sys.exit(main())
