"""Offset-free tracking (cosim.mpc.disturbance) against a plant the controller's model does not describe."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

SCENARIO = Path(__file__).resolve().parent.parent / "balloon_app" / "scenarios" / "paper_closed_loop.toml"
#: Heavier payload, more balloon drag, an unmeasured steady wind: the controller's model has 1 kg, 0.47, calm air.
MISMATCH = {"plant.payload.mass": 1.5, "plant.balloon.drag_coefficient": 0.65, "plant.wind.vy": -0.2}


def run_paper_task(built_fmus, folder: Path, stop_time: float, overrides: dict) -> dict:
    from balloon_app.build import pack_source
    from orchestrator.results import read_results
    from orchestrator.run import RunOptions, run

    archive = pack_source(SCENARIO, built_fmus["BalloonPlant"].parent, folder / "paper.ssp")
    result = run(archive, RunOptions(out=folder / "run", stop_time=stop_time, overrides=overrides))
    assert result.status == "completed", result.error
    return read_results(folder / "run")


def payload_error(d) -> np.ndarray:
    return np.column_stack([d[f"plant.payload.{a}"] - d[f"mpc.ref.{a}"] for a in "xyz"])


@pytest.mark.parametrize("kind", ["ltv", "nmpc"])
def test_the_estimate_removes_the_offset_of_a_mismatched_plant(built_fmus, tmp_path, kind):
    d = run_paper_task(built_fmus, tmp_path / "with", 70.0, {**MISMATCH, "mpc.controller.kind": kind})
    t, error = d["time"], payload_error(d)
    window = (t >= 30.0) & (t <= 40.0)
    assert np.linalg.norm(error[window], axis=1).max() < 0.01  # under 1 cm over 30-40 s
    # offset-free: the horizontal error goes to zero; the 1.5 kg payload stretches its string by
    # (1.5 - 1) kg g / k = 0.25 mm more than the model's rigid pendulum: the only vertical offset left
    assert np.abs(error[-1, 0:2]).max() < 0.5e-3
    stretch = 0.5 * 9.81 / 2.0e4
    assert error[-1, 2] == pytest.approx(-stretch, abs=0.6e-3)
    # the estimated horizontal force (balloon and payload) pushes downwind, along -y
    force = np.array([d["mpc.estimate.balloon.fx"][-1] + d["mpc.estimate.payload.fx"][-1],
                      d["mpc.estimate.balloon.fy"][-1] + d["mpc.estimate.payload.fy"][-1]])
    assert force[1] < 0 and abs(force[0]) < 0.2 * abs(force[1])


def test_without_the_estimate_the_same_plant_stays_off(built_fmus, tmp_path):
    d = run_paper_task(built_fmus, tmp_path, 70.0, {**MISMATCH, "mpc.mpc.disturbance_gain": 0.0})
    t, error = d["time"], payload_error(d)
    assert np.linalg.norm(error[(t >= 30.0) & (t <= 40.0)], axis=1).max() > 0.012
    assert np.abs(error[-1, 0:2]).max() > 3e-3  # a steady offset: what the estimate is for
    for name in ("balloon.fx", "balloon.fy", "balloon.tz", "payload.fz"):
        assert np.all(d[f"mpc.estimate.{name}"] == 0.0)  # switched off: no estimate at all
