"""The campaign metrics of the balloon scenarios: tracking, swing, tensions, solve times.

Options (a campaign spec's [metrics] table; defaults: the shipped scenarios' column names):
payload (columns <payload>.x/y/z), reference (<reference>.x/y/z), swing_rates,
tensions, solve_time.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from orchestrator.application import MetricSet

TRACKING_OPTIONS: dict[str, Any] = {
    "payload": "plant.payload",
    "reference": "mpc.ref",
    "swing_rates": ("plant.payload.dphi", "plant.payload.dtheta"),
    "tensions": ("plant.tether1.tension", "plant.tether2.tension", "plant.tether3.tension"),
    "solve_time": "mpc.solve_time",
}
TRACKING_METRICS = ("tracking_rms_m", "tracking_max_settled_m", "swing_max_settled_rad_s", "tension_min_n",
                    "slack", "solve_time_median_s", "solve_time_max_s")


def tracking_metrics(d: Mapping[str, np.ndarray], options: Mapping[str, Any], settle_time: float | None) -> dict[str, Any]:
    """Metrics of one run's results; NaN where the scenario lacks the columns.

    tracking error e(t) = |payload - reference| [m]; "settled": t >= settle_time (default:
    the last quarter of the run); swing: the largest |rate| of ``swing_rates`` [rad/s];
    slack: any tension <= 0 at any time; solve times [s]: the distinct values of ``solve_time``.
    """
    t = d["time"]
    start = settle_time if settle_time is not None else t[0] + 0.75 * (t[-1] - t[0])
    settled = t >= start
    out: dict[str, Any] = dict.fromkeys(TRACKING_METRICS, math.nan)
    out["slack"] = None
    axes = [f"{options['payload']}.{a}" for a in "xyz"], [f"{options['reference']}.{a}" for a in "xyz"]
    if all(c in d for c in axes[0] + axes[1]):
        error = np.sqrt(sum((d[p] - d[r]) ** 2 for p, r in zip(*axes)))
        out["tracking_rms_m"] = float(np.sqrt(np.mean(error**2)))
        out["tracking_max_settled_m"] = float(error[settled].max()) if settled.any() else math.nan
    swing = [d[c] for c in options["swing_rates"] if c in d]
    if swing and settled.any():
        out["swing_max_settled_rad_s"] = float(max(np.abs(s[settled]).max() for s in swing))
    tensions = [d[c] for c in options["tensions"] if c in d]
    if tensions:
        out["tension_min_n"] = float(min(s.min() for s in tensions))
        out["slack"] = bool(out["tension_min_n"] <= 0.0)
    if options["solve_time"] in d:
        samples = np.unique(d[options["solve_time"]][d[options["solve_time"]] > 0])
        if samples.size:
            out["solve_time_median_s"] = float(np.median(samples))
            out["solve_time_max_s"] = float(samples.max())
    return out


TRACKING = MetricSet("tracking", tracking_metrics, TRACKING_METRICS, TRACKING_OPTIONS,
                     headline="tracking_max_settled_m", headline_label="max payload tracking error, settled [m]")
