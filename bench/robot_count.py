"""The paper's task with 3, 4 and 6 robots: tracking, and the MPC's solve times (median and worst) per robot
count for ltv and nmpc, with their ratio to three robots, in one run of the shipped scenarios.

    python bench/robot_count.py

Solve times are Mpc.fmu's ``solve_time`` output at each sample (every 1 s of the 40 s task): the wall time of
one controller computation on this machine. Tracking is the paper's figures (bench/common.py tracking_row).
"""

from __future__ import annotations

import argparse
import statistics

import numpy as np

from common import robot_numbers, run_variants, tracking_row

#: The shipped scenario of each robot count.
SCENARIOS = {3: "paper_closed_loop", 4: "paper_four_robots", 6: "paper_six_robots"}
KINDS = ("ltv", "nmpc")


def solve_times(d) -> np.ndarray:
    """[s] Mpc.fmu's solve_time at its samples: the outputs published 0.05 s (one base step) after each."""
    t = d["time"]
    sampled = np.isclose(np.mod(t - 0.05 + 1e-9, 1.0), 0.0, atol=1e-6)
    return d["mpc.solve_time"][sampled]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.parse_args(argv)
    print("| robots | MPC | error 30-40 s (max) | min tension | solve median | solve worst | median / 3 robots |")
    print("|---|---|---|---|---|---|---|")
    base = {}
    for robots, scenario in SCENARIOS.items():
        runs = run_variants(scenario, {kind: {"mpc.controller.kind": kind} for kind in KINDS})
        for kind, d in runs.items():
            if len(robot_numbers(d)) != robots:
                raise SystemExit(f"{scenario}: {len(robot_numbers(d))} robots, expected {robots}")
            row, times = tracking_row(d), solve_times(d)
            median = statistics.median(times)
            base.setdefault(kind, median)
            print(f"| {robots} | {kind} | {row['max_error'] * 1e3:.1f} mm | {row['min_tension']:.2f} N | "
                  f"{median * 1e3:.1f} ms | {times.max() * 1e3:.1f} ms | {median / base[kind]:.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
