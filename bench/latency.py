"""The MPC's latency: its command one whole sample after the measurement against one base step after it.

`paper_closed_loop` with Mpc.fmu communicating every 1 s (the paper's grid: the command computed at t
applies from t + 1 s) and every base step (0.05 s, the default: it still samples every 1 s, and the
command applies from t + 0.05 s); the OCP models each latency. ltv and nmpc. Printed: the paper's
figures at 30-40 s, the largest acceleration and the smallest tether tension.

    python bench/latency.py
"""

from __future__ import annotations

import sys

from common import run_variants, tracking_row  # noqa: E402


def main() -> int:
    variants, steps = {}, {}
    for kind in ("ltv", "nmpc"):
        for latency, step in (("1 s (Mpc.fmu step 1 s)", 1.0), ("0.05 s (Mpc.fmu step 0.05 s, default)", None)):
            label = f"{kind}, latency {latency}"
            variants[label] = {"mpc.controller.kind": kind}
            if step is not None:
                steps[label] = {"mpc": step}
    runs = run_variants("paper_closed_loop", variants, steps=steps)
    print("| run | max error 30-40 s [mm] | RMS error 30-40 s [mm] | max swing rate 30-40 s [rad/s] | "
          "max acceleration [m/s2] | min tension [N] |")
    print("|---|---|---|---|---|---|")
    for label, d in runs.items():
        r = tracking_row(d)
        print(f"| {label} | {1e3 * r['max_error']:.1f} | {1e3 * r['rms_error']:.1f} | {r['max_swing']:.4f} | "
              f"{r['max_accel']:.3f} | {r['min_tension']:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
