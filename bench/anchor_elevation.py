"""The paper's Cases 1-3 under both readings of "tethers fixed at an elevation angle of 30 deg from the equator":
anchors 30 deg above the equator (the plant's default) and 30 deg below it.

For each Case and reading: the payload's residual sway after the moves end (the largest half range between
neighbouring extremes of its position along the move, after ``--settle`` s), and the period and damping ratio of the
dominant oscillation of the payload's horizontal position along the move (from the extremes of the signal:
their spacing and logarithmic decrement). Figures of both readings go to docs/figures/anchors/.

    python bench/anchor_elevation.py [--settle 12]
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
from pathlib import Path

import numpy as np

from common import REPO, ensure_built  # noqa: E402

READINGS = {"above (+30 deg, the plant's)": math.radians(30.0), "below (-30 deg)": -math.radians(30.0)}


def sway(t: np.ndarray, signal: np.ndarray, settle: float) -> tuple[float, float, float]:
    """(residual sway amplitude [m], period [s], damping ratio) of ``signal`` after ``settle``.

    The extremes of the signal alternate; the amplitude is the largest half range between neighbouring
    extremes, the period twice their mean spacing, the damping ratio from the logarithmic decrement of the
    half ranges one period apart: zeta = d / sqrt(4 pi^2 + d^2).
    """
    after = t >= settle
    x, times = signal[after], t[after]
    slope = np.diff(x)
    turns = [k + 1 for k in range(len(slope) - 1) if slope[k] * slope[k + 1] < 0]
    if len(turns) < 2:
        return float(np.ptp(x) / 2), math.nan, math.nan
    halves = np.abs(np.diff(x[turns])) / 2
    period = 2.0 * float(np.mean(np.diff(times[turns])))
    if len(halves) < 3:
        return float(halves.max()), period, math.nan
    decrement = float(np.mean(np.log(halves[:-2] / halves[2:])))
    return float(halves.max()), period, decrement / math.sqrt(4 * math.pi**2 + decrement**2)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--settle", type=float, default=12.0, help="start of the residual window [s] (moves end at 10 s)")
    parser.add_argument("--stop-time", type=float, default=60.0, help="end of the runs [s] (the Cases' own end: 25 s)")
    args = parser.parse_args()
    ensure_built()
    from orchestrator.results import read_results
    from orchestrator.run import RunOptions, run

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figures = REPO / "docs" / "figures" / "anchors"
    figures.mkdir(parents=True, exist_ok=True)
    print(f"Cases run to {args.stop_time:g} s; the moves end at 10 s, the window starts at {args.settle:g} s.\n")
    print(f"| case | anchors | residual sway amplitude after {args.settle:g} s [mm] | period [s] | damping ratio |")
    print("|---|---|---|---|---|")
    with tempfile.TemporaryDirectory(prefix="cosim-anchors-") as scratch:
        for case, axis in (("case1", "x"), ("case2", "y"), ("case3", "x")):
            figure, ax = plt.subplots(figsize=(7, 3))
            for label, elevation in READINGS.items():
                out = Path(scratch) / f"{case}_{elevation:+.2f}"
                result = run(REPO / "build" / "scenarios" / f"{case}.ssp",
                             RunOptions(out=out, stop_time=args.stop_time,
                                        overrides={"plant.tether.attach_elevation": elevation}))
                if result.status != "completed":
                    print(f"| {case} | {label} | failed: {result.error} | | |")
                    continue
                d = read_results(out)
                excursion, period, zeta = sway(d["time"], d[f"plant.payload.{axis}"], args.settle)
                print(f"| {case} | {label} | {1e3 * excursion:.1f} | {period:.2f} | {zeta:.3f} |")
                ax.plot(d["time"], d[f"plant.payload.{axis}"], label=f"anchors {label}")
            ax.set_xlabel("time [s]")
            ax.set_ylabel(f"payload {axis} [m]")
            ax.set_title(f"{case}: payload {axis} under both readings of the anchors' elevation")
            ax.grid(True, alpha=0.4)
            ax.legend(fontsize=8)
            figure.tight_layout()
            figure.savefig(figures / f"{case}.png", dpi=100)
            plt.close(figure)
    return 0


if __name__ == "__main__":
    sys.exit(main())
