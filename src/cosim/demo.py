"""Main demo at this stage: the balloon released from its static equilibrium
while the UGVs perform the paper's experiment Case 3 (UGV 1 along +X, UGVs 2
and 3 along -X), which lowers the payload. Writes a CSV and a PNG plot.

    python -m cosim.demo --out out/case3
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path


from .parameters import PlantParams, TetherParams, UgvParams
from .profiles import paper_case
from .simulate import SimulationResult, feedforward_command, ring_positions, simulate

#: Radius [m] of the UGV ring in the demo: the payload hangs about 0.43 m above the ground.
DEMO_RING_RADIUS = 3.5


def run_case(case: int, tether_model: str = "elastic", t_end: float = 20.0) -> SimulationResult:
    """Simulate the paper's experiment ``case`` with default parameters."""
    params = PlantParams(tethers=TetherParams(model=tether_model))
    moves = paper_case(case)
    return simulate(params, UgvParams(), ring_positions(DEMO_RING_RADIUS), feedforward_command(moves), t_end)


def plot_result(result: SimulationResult, path: Path, title: str) -> None:
    """Payload position, swing rates and tether tensions against time, as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    t = result.time
    for axis in "xyz":
        axes[0].plot(t, result[f"payload.{axis}"], label=f"payload {axis}")
    axes[0].set_ylabel("position [m]")
    for name in ("dphi", "dtheta"):
        axes[1].plot(t, result[f"payload.{name}"], label=name)
    axes[1].set_ylabel("swing rate [rad/s]")
    for name in [n for n in result.signals if n.endswith(".tension")]:
        axes[2].plot(t, result[name], label=name.split(".")[0])
    axes[2].set_ylabel("tension [N]")
    axes[2].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(True)
        ax.legend(loc="best", fontsize=8)
    axes[0].set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    """The command line entry point; returns the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/case3"), help="output folder")
    parser.add_argument("--tether-model", choices=("elastic", "rigid"), default="elastic")
    parser.add_argument("--t-end", type=float, default=20.0, help="simulated time [s]")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    result = run_case(3, args.tether_model, args.t_end)
    wall = time.perf_counter() - started
    result.write_csv(args.out / "results.csv")
    plot_result(result, args.out / "case3.png", f"Paper Case 3 (UGVs apart), {args.tether_model} tethers")
    z = result["payload.z"]
    print(f"simulated {args.t_end:g} s in {wall:.2f} s wall; payload z {z[0]:.3f} m -> {z[-1]:.3f} m")
    print(f"wrote {args.out / 'results.csv'} and {args.out / 'case3.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
