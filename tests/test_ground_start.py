"""The shipped true ground start (paper_ground_start): slack string, the payload's whole weight on the ground,
lift-off under control with a bounded snatch, then the paper's waypoints."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from cosim.parameters import PayloadParams

SCENARIO = Path(__file__).resolve().parent.parent / "balloon_app" / "scenarios" / "paper_ground_start.toml"
G = 9.81


def run_ground_start(built_fmus, folder: Path, **overrides):
    from balloon_app.build import pack_source
    from orchestrator.results import read_results
    from orchestrator.run import RunOptions, run

    archive = pack_source(SCENARIO, built_fmus["BalloonPlant"].parent, folder / "ground.ssp")
    result = run(archive, RunOptions(out=folder / "run", overrides=overrides))
    assert result.status == "completed", result.error
    return read_results(folder / "run")


def snatch_bound(liftoff_speed: float) -> float:
    """Peak string tension [N] if the string came taut at ``liftoff_speed`` under a rigid, unyielding anchor:
    m g + v sqrt(k m) (an undamped spring of stiffness k caught at speed v). The balloon and its tethers
    yield, so the real peak is lower."""
    payload = PayloadParams()
    return payload.mass * G + liftoff_speed * math.sqrt(payload.tether_stiffness * payload.mass)


@pytest.mark.parametrize("kind", ["ltv", "nmpc"])
def test_the_payload_starts_on_the_ground_lifts_off_gently_and_tracks(built_fmus, tmp_path, kind):
    d = run_ground_start(built_fmus, tmp_path, **{"mpc.controller.kind": kind})
    t, weight = d["time"], PayloadParams().mass * G
    assert d["plant.payload.tension"][0] == 0.0  # the string is slack
    assert d["plant.ground.normal_force"][0] == pytest.approx(weight, rel=1e-9)  # all the weight on the ground
    airborne = d["plant.ground.normal_force"] == 0.0
    lift_off = t[np.argmax(airborne)]
    assert 1.0 < lift_off < 15.0 and airborne[t >= lift_off + 1.0].all()
    peak = d["plant.payload.tension"].max()
    assert weight < peak < snatch_bound(0.02)  # the default liftoff_speed: 0.02 m/s
    error = np.sqrt(sum((d[f"plant.payload.{a}"] - d[f"mpc.ref.{a}"]) ** 2 for a in "xyz"))
    assert error[(t >= 30.0) & (t <= 40.0)].max() < 0.01
    assert min(d[f"plant.tether{i}.tension"].min() for i in (1, 2, 3)) > 0.0
    assert set(d["mpc.status"]) == {0.0}


def test_a_faster_lift_off_snatches_harder(built_fmus, tmp_path):
    gentle = run_ground_start(built_fmus, tmp_path / "gentle")["plant.payload.tension"].max()
    fast = run_ground_start(built_fmus, tmp_path / "fast", **{"mpc.mpc.liftoff_speed": 10.0})["plant.payload.tension"]
    assert fast.max() > gentle + 0.5
