"""The formation, heading and rest terms of the MPC's cost (cosim.mpc.formation) against the paper's cost.

Runs `paper_closed_loop` for 120 s with ltv and nmpc, each with the default cost and with the paper's
(``weight_formation = weight_heading = weight_ugv_speed = 0``). Printed per run: the formation's largest
turn about its centroid, the balloon's largest yaw and yaw rate after 60 s, the robots' largest speed
after 60 s, and the paper's figures (error and swing at 30-120 s, largest acceleration). Then the same
for `paper_wind` (gusts) with ltv.

    python bench/formation_hold.py
"""

from __future__ import annotations

import sys

import numpy as np

from common import run_variants  # noqa: E402

PAPER_COST = {"mpc.mpc.weight_formation": 0.0, "mpc.mpc.weight_heading": 0.0, "mpc.mpc.weight_ugv_speed": 0.0}
ROBOTS = (1, 2, 3)


def formation_turn_deg(d) -> np.ndarray:
    """Mean turn of the robots' bearings about their centroid since t = 0 [deg]."""
    x = np.column_stack([d[f"ugv{i}.x"] for i in ROBOTS])
    y = np.column_stack([d[f"ugv{i}.y"] for i in ROBOTS])
    bearing = np.unwrap(np.arctan2(y - y.mean(axis=1, keepdims=True), x - x.mean(axis=1, keepdims=True)), axis=0)
    return np.degrees((bearing - bearing[0]).mean(axis=1))


def row(label: str, d) -> str:
    t = d["time"]
    late, settled = t >= 60.0, t >= 30.0
    speeds = np.hypot(np.column_stack([d[f"ugv{i}.vx"] for i in ROBOTS]), np.column_stack([d[f"ugv{i}.vy"] for i in ROBOTS]))
    error = np.sqrt(sum((d[f"plant.payload.{a}"] - d[f"mpc.ref.{a}"]) ** 2 for a in "xyz"))
    swing = max(np.abs(d[f"plant.payload.d{a}"][settled]).max() for a in ("phi", "theta"))
    accel = np.abs(np.column_stack([d[f"ugv{i}.applied_a{a}"] for i in ROBOTS for a in "xy"])).max()
    return (f"| {label} | {np.abs(formation_turn_deg(d)).max():.2f} | {np.abs(d['plant.balloon.psi']).max():.3f} | "
            f"{np.abs(d['plant.balloon.dpsi'][late]).max():.5f} | {1e3 * speeds[late].max():.1f} | "
            f"{1e3 * error[(t >= 30.0) & (t <= 40.0)].max():.1f} | {1e3 * error[settled].max():.1f} | {swing:.4f} | "
            f"{accel:.3f} |")


def main() -> int:
    variants = {f"{kind}, {cost}": {"mpc.controller.kind": kind, **(PAPER_COST if cost == "paper's cost" else {})}
                for kind in ("ltv", "nmpc") for cost in ("default cost", "paper's cost")}
    runs = run_variants("paper_closed_loop", variants, stop_time=120.0)
    print("| run | formation turn, max [deg] | balloon yaw, max [rad] | yaw rate after 60 s, max [rad/s] | "
          "robot speed after 60 s, max [mm/s] | error 30-40 s, max [mm] | error 30-120 s, max [mm] | "
          "swing rate 30-120 s, max [rad/s] | acceleration, max [m/s2] |")
    print("|---|---|---|---|---|---|---|---|---|")
    for label, d in runs.items():
        print(row(label, d))
    gusts = run_variants("paper_wind", {"ltv, default cost, gusts": {}, "ltv, paper's cost, gusts": PAPER_COST},
                         stop_time=120.0)
    for label, d in gusts.items():
        print(row(label, d))
    return 0


if __name__ == "__main__":
    sys.exit(main())
