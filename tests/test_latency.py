"""Mpc.fmu samples every mpc.sample_time but communicates every base step: its command reaches the robots one
base step after the measurement, and the MPC models that latency."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

SCENARIO = Path(__file__).resolve().parent.parent / "balloon_app" / "scenarios" / "paper_closed_loop.toml"


def run_with_mpc_step(built_fmus, folder: Path, mpc_step: float | None, stop_time: float | None = None, **overrides):
    from balloon_app.build import pack_source
    from orchestrator.run import RunOptions, load_scenario, run_scenario
    from orchestrator.timebase import seconds_to_ns

    archive = pack_source(SCENARIO, built_fmus["BalloonPlant"].parent, folder / "paper.ssp")
    scenario = load_scenario(archive)
    if mpc_step is not None:
        scenario = replace(scenario, components=[replace(c, step_ns=seconds_to_ns(mpc_step)) if c.name == "mpc" else c
                                                 for c in scenario.components])
    return run_scenario(scenario, RunOptions(out=folder / "run", stop_time=stop_time, overrides=overrides), archive)


def change_times(d, column: str) -> np.ndarray:
    values, t = d[column], d["time"]
    return t[1:][np.abs(np.diff(values)) > 0]


def test_commands_change_one_base_step_after_each_sample(built_fmus, tmp_path):
    from orchestrator.results import read_results

    result = run_with_mpc_step(built_fmus, tmp_path, None, stop_time=12.0)
    assert result.status == "completed", result.error
    d = read_results(tmp_path / "run")
    for column in ("mpc.ugv1.ax", "mpc.ugv2.ay", "mpc.solve_time"):
        times = change_times(d, column)
        assert len(times) >= 5
        assert np.allclose(np.mod(times, 1.0), 0.05, atol=1e-9), (column, times)  # t = k s + one base step
    # the robots get it as their input at k + 0.05 s and move under it over [k + 0.05, k + 0.1]; the row at
    # t holds the outputs of the step ending at t, so their applied acceleration shows it from k + 0.1 s
    applied = change_times(d, "ugv1.applied_ax")
    assert np.allclose(np.mod(applied, 1.0), 0.1, atol=1e-9)


def test_the_short_latency_tracks_and_damps_better_than_a_whole_sample(built_fmus, tmp_path):
    from orchestrator.results import read_results

    figures = {}
    for label, step in (("short", None), ("sample", 1.0)):
        assert run_with_mpc_step(built_fmus, tmp_path / label, step).status == "completed"
        d = read_results(tmp_path / label / "run")
        t = d["time"]
        window = (t >= 30.0) & (t <= 40.0)
        error = np.sqrt(sum((d[f"plant.payload.{a}"] - d[f"mpc.ref.{a}"]) ** 2 for a in "xyz"))
        swing = max(np.abs(d[f"plant.payload.d{a}"][window]).max() for a in ("phi", "theta"))
        figures[label] = (error[window].max(), swing)
    assert figures["short"][0] < 0.01 and figures["short"][0] < 0.8 * figures["sample"][0]
    assert figures["short"][1] < 0.5 * figures["sample"][1]


@pytest.mark.parametrize("step, message", [(0.3, "must divide mpc.sample_time = 1 s"),
                                           (2.0, "must divide mpc.sample_time = 1 s")])
def test_a_communication_step_that_does_not_divide_the_sample_time_is_refused(built_fmus, tmp_path, step, message):
    result = run_with_mpc_step(built_fmus, tmp_path, step, stop_time=4.0)
    assert result.status == "failed"
    assert f"communication step {step:g} s at t = 0 s: {message}" in result.error
