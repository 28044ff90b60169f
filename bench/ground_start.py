"""The true ground start (`paper_ground_start`): lift-off and the string's snatch, ltv and nmpc.

The payload rests on the ground with its string slack; the MPC holds its reference over the payload and raises
it at ``mpc.liftoff_speed`` (0.02 m/s) while the string is slack; also run with the rise unbounded
(``liftoff_speed`` = 10 m/s). Printed: lift-off time, peak string tension against the payload's weight, and
the paper's figures at 30-40 s.

    python bench/ground_start.py
"""

from __future__ import annotations

import sys

import numpy as np

from common import run_variants, tracking_row  # noqa: E402

WEIGHT = 9.81  # [N]: the 1 kg payload's


def main() -> int:
    variants = {f"{kind}, {label}": {"mpc.controller.kind": kind, **extra}
                for kind in ("ltv", "nmpc")
                for label, extra in (("liftoff_speed 0.02 m/s (default)", {}),
                                     ("liftoff_speed 10 m/s", {"mpc.mpc.liftoff_speed": 10.0}))}
    runs = run_variants("paper_ground_start", variants)
    print("| run | lift-off [s] | peak string tension [N] | peak / weight | max error 30-40 s [mm] | "
          "max swing rate 30-40 s [rad/s] | min robot tether tension [N] |")
    print("|---|---|---|---|---|---|---|")
    for label, d in runs.items():
        t = d["time"]
        lift_off = t[np.argmax(d["plant.ground.normal_force"] == 0.0)]
        peak = d["plant.payload.tension"].max()
        r = tracking_row(d)
        print(f"| {label} | {lift_off:.2f} | {peak:.2f} | {peak / WEIGHT:.3f} | {1e3 * r['max_error']:.1f} | "
              f"{r['max_swing']:.4f} | {r['min_tension']:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
