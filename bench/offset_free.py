"""Offset-free MPC (cosim.mpc.disturbance) against plants the controller's model does not describe.

`paper_closed_loop` (40 s) with the plant's payload mass (0.7, 1.0, 1.5 kg; the model: 1 kg), the
balloon's drag coefficient (0.35, 0.65; the model: 0.47) and an unmeasured steady wind (none, 0.2 m/s
along +x, 0.2 m/s along -y; the MPC is told calm air) varied together, each with the disturbance
estimate (the default) and without it (``mpc.disturbance_gain = 0``), for ltv and nmpc. Printed: the
largest payload error at 30-40 s per case, then the worst case of each column.

    python bench/offset_free.py
"""

from __future__ import annotations

import itertools
import sys

from common import run_variants, tracking_row  # noqa: E402

MASSES = (0.7, 1.0, 1.5)  # [kg]
DRAGS = (0.35, 0.65)
WINDS = {"calm": {}, "0.2 m/s +x": {"plant.wind.vx": 0.2}, "0.2 m/s -y": {"plant.wind.vy": -0.2}}
COLUMNS = [(kind, gain) for kind in ("ltv", "nmpc") for gain in ("estimate", "none")]


def main() -> int:
    cases = list(itertools.product(MASSES, DRAGS, WINDS))
    variants = {}
    for (mass, drag, wind), (kind, gain) in itertools.product(cases, COLUMNS):
        variants[(mass, drag, wind, kind, gain)] = {
            "plant.payload.mass": mass, "plant.balloon.drag_coefficient": drag, **WINDS[wind],
            "mpc.controller.kind": kind, **({"mpc.mpc.disturbance_gain": 0.0} if gain == "none" else {})}
    runs = run_variants("paper_closed_loop", {str(k): v for k, v in variants.items()})
    errors = {k: 1e3 * tracking_row(runs[str(k)])["max_error"] for k in variants}
    header = " | ".join(f"{kind}, {'with' if gain == 'estimate' else 'without'} estimate" for kind, gain in COLUMNS)
    print(f"| payload [kg] | balloon drag | wind | {header} |")
    print("|---|---|---|" + "---|" * len(COLUMNS))
    for mass, drag, wind in cases:
        cells = " | ".join(f"{errors[(mass, drag, wind, kind, gain)]:.1f}" for kind, gain in COLUMNS)
        print(f"| {mass} | {drag} | {wind} | {cells} |")
    worst = " | ".join(f"**{max(errors[(*c, kind, gain)] for c in cases):.1f}**" for kind, gain in COLUMNS)
    print(f"| worst | | | {worst} |")
    print("\nlargest payload error at 30-40 s [mm] of the paper's task")
    return 0


if __name__ == "__main__":
    sys.exit(main())
