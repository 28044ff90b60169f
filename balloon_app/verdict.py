"""Whether a balloon run did its task: the application's judge (orchestrator.verdict).

Judged from results.csv against the scenario's ``[task]`` criteria:

- ``degraded_share`` (default 0.1): the controller's status (Mpc.fmu's ``status``,
  cosim.controller_status) may differ from ok for at most this share of its samples:
  braking, a previous plan, a robot stopped, a late solve all count;
- ``tolerance`` [m] (default: not judged): the largest distance |r_P - r_ref| of the payload
  from its reference at t >= ``settle_time`` [s] (default: the last quarter of the run);
- ``taut`` (default false): every tether's tension above zero at t >= ``settle_time``.

Column names default to the shipped scenarios' (``payload = "plant.payload"``,
``reference = "mpc.ref"``, ``status = "mpc.status"``, ``tensions = "plant.tether"``); a
criterion whose columns were not recorded, or whose window the run did not reach, is
reported as not judged (Verdict.unjudged, printed after the run). A run without [task]
and without a status column is clean.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from cosim.controller_status import ControllerStatus
from orchestrator.verdict import FinishedRun, Verdict

#: The criteria a [task] table may hold, with their defaults (None: not judged).
CRITERIA: dict[str, Any] = {"degraded_share": 0.1, "tolerance": None, "settle_time": None, "taut": False,
                            "payload": "plant.payload", "reference": "mpc.ref", "status": "mpc.status",
                            "tensions": "plant.tether"}


def judge_run(run: FinishedRun) -> Verdict:
    """The verdict on one finished run (the module docstring)."""
    task = task_criteria(run.task)
    d = run.results()
    t = d["time"]
    if t.size == 0:
        return Verdict(("no results were recorded: nothing to judge",))
    settle = float(task["settle_time"]) if task["settle_time"] is not None else t[0] + 0.75 * (t[-1] - t[0])
    window = t >= settle - 1e-9
    reasons: list[str] = []
    unjudged: list[str] = []
    measured: dict[str, Any] = {"settle_time": settle}
    reasons += _status_reasons(d, task, measured)
    if (task["tolerance"] is not None or task["taut"]) and not window.any():
        unjudged.append(f"tracking and tensions: the run ended at {t[-1]:g} s, before task.settle_time {settle:g} s")
    elif task["tolerance"] is not None:
        _tracking(d, t, window, settle, task, measured, reasons, unjudged)
    if task["taut"] and window.any():
        _slack(d, t, window, task, measured, reasons, unjudged)
    return Verdict(tuple(reasons), measured, tuple(unjudged))


def task_criteria(task: Mapping[str, Any]) -> dict[str, Any]:
    """CRITERIA with the scenario's values; ValueError naming an unknown criterion."""
    unknown = sorted(set(task) - set(CRITERIA))
    if unknown:
        raise ValueError(f"task.{unknown[0]}: unknown criterion (known: {', '.join(sorted(CRITERIA))})")
    return {**CRITERIA, **task}


def _status_reasons(d: Mapping[str, np.ndarray], task: Mapping[str, Any], measured: dict) -> list[str]:
    """The controller's samples that were not ok, if more than ``degraded_share`` of them."""
    column = task["status"]
    if column not in d:
        return []
    status = d[column][np.isfinite(d[column])].astype(int)
    if status.size == 0:
        return []
    bad = status != ControllerStatus.OK
    share = float(bad.mean())
    measured["degraded_status_share"] = share
    if share <= float(task["degraded_share"]):
        return []
    counts = {code: int((status == code).sum()) for code in np.unique(status[bad])}
    kinds = ", ".join(f"{_status_name(code)} {100.0 * n / status.size:.0f} %" for code, n in counts.items())
    return [f"the controller's status was not ok for {100.0 * share:.0f} % of the run ({kinds}; "
            f"task.degraded_share {float(task['degraded_share']):g})"]


def _status_name(code: int) -> str:
    try:
        return ControllerStatus(code).name.lower().replace("_", " ")
    except ValueError:
        return f"status {code}"


def _tracking(d, t, window, settle: float, task, measured: dict, reasons: list, unjudged: list) -> None:
    """A reason if the payload was further from its reference than ``tolerance`` after ``settle_time``."""
    columns = [f"{task[k]}.{a}" for k in ("payload", "reference") for a in "xyz"]
    missing = [c for c in columns if c not in d]
    if missing:
        unjudged.append(f"tracking: column {missing[0]} was not recorded")
        return
    error = np.sqrt(sum((d[f"{task['payload']}.{a}"] - d[f"{task['reference']}.{a}"]) ** 2 for a in "xyz"))
    worst = int(np.argmax(np.where(window, error, -np.inf)))
    measured["tracking_max_settled_m"] = float(error[worst])
    tolerance = float(task["tolerance"])
    if error[worst] > tolerance:
        reasons.append(f"the payload was {error[worst]:.3f} m from its reference at t = {t[worst]:g} s "
                       f"(after task.settle_time {settle:g} s; task.tolerance {tolerance:g} m)")


def _slack(d, t, window, task, measured: dict, reasons: list, unjudged: list) -> None:
    """A reason per tether (up to three) without tension after ``settle_time``."""
    prefix = task["tensions"]
    tethers = [c for c in d if c.startswith(prefix) and c.endswith(".tension")]
    if not tethers:
        unjudged.append(f"tensions: no column {prefix}N.tension was recorded")
        return
    measured["tension_min_settled_n"] = float(min(d[c][window].min() for c in tethers))
    slack = [(c, t[window][np.argmax(d[c][window] <= 0.0)]) for c in tethers if (d[c][window] <= 0.0).any()]
    reasons += [f"{c.removesuffix('.tension').split('.')[-1]} slack from t = {when:g} s (task.taut)" for c, when in slack[:3]]
