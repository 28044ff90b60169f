"""The closed loop when the plant is not the MPC's model: corners of the robustness envelope (bench/robustness.py
runs the whole grid), each judged by the application's verdict against the scenario's [task] (3 cm after 30 s,
tethers taut, the controller ok for 90 % of its samples); and the computation time of a solve taken into account.

Expectations: a mismatch of the geometry the MPC measures (tether length, string length, balloon diameter) or
of forces its disturbance observer estimates must leave the task done; what it cannot do must end degraded.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

SCENARIO = Path(__file__).resolve().parent.parent / "balloon_app" / "scenarios" / "paper_closed_loop.toml"
ROBOTS = (1, 2, 3)


def judged_run(built_fmus, folder: Path, stop_time: float | None = None, **overrides):
    """paper_closed_loop with ``overrides`` (plant.* only: the MPC keeps the nominal model), judged."""
    from balloon_app.build import pack_source
    from balloon_app.library import model_library
    from orchestrator.results import read_results
    from orchestrator.run import RunOptions, run

    archive = pack_source(SCENARIO, built_fmus["BalloonPlant"].parent, folder / "paper.ssp")
    result = run(archive, RunOptions(out=folder / "run", stop_time=stop_time, overrides=overrides,
                                     library=model_library()))
    return result, read_results(folder / "run") if (folder / "run" / "results.csv").exists() else None


@pytest.mark.parametrize("mismatch", [
    {"plant.tether.length": 3.88},  # 3 % short: every QP was infeasible at 1 % (braking all run, 1.4 m off)
    {"plant.tether.length": 4.12},
    {"plant.payload.tether_length": 0.97},  # 3 % short: read as a slack string at 1 % (pinned 1.4 m off)
    {"plant.payload.tether_length": 1.03},
    {"plant.balloon.diameter": 2.2 * 0.97},  # less lift: the payload rested on the ground and read as slack
], ids=["tether-3%", "tether+3%", "string-3%", "string+3%", "diameter-3%"])
def test_a_geometric_mismatch_leaves_the_task_done(built_fmus, tmp_path, mismatch):
    result, d = judged_run(built_fmus, tmp_path, **mismatch)
    assert result.status == "completed", (result.error, result.verdict.reasons)
    measured = result.verdict.measured
    assert measured["tracking_max_settled_m"] < 0.03 and measured["tension_min_settled_n"] > 0.0
    assert set(np.unique(d["mpc.status"])) == {0.0}  # never braking, soft or on a previous plan


@pytest.mark.parametrize("slip", [0.02, 0.05])
def test_wheels_in_the_loop_with_slip(built_fmus, tmp_path, slip):
    """Every robot down to its wheels, the MPC fed their odometry (which slips with them). 2 % slip tracks (it ended
    non-physical at 38.6 s, a tether at 217 N, when the MPC held the model's tether lengths); at 5 % the payload
    trails the moving reference by about 5 % of the robots' travel and is back within 3 cm only after about 40 s:
    the run is degraded, honestly, and the payload within 1 cm at 60 s."""
    wheels = {**{f"ugv{i}.drive": "wheels" for i in ROBOTS}, **{f"ugv{i}.slip": slip for i in ROBOTS}}
    result, d = judged_run(built_fmus, tmp_path, stop_time=60.0, **wheels)
    error = np.sqrt(sum((d[f"plant.payload.{a}"] - d[f"mpc.ref.{a}"]) ** 2 for a in "xyz"))
    assert error[-1] < 0.01 and min(d[f"plant.tether{i}.tension"].min() for i in ROBOTS) > 1.0
    if slip < 0.03:
        assert result.status == "completed", (result.error, result.verdict.reasons)
        assert result.verdict.measured["tracking_max_settled_m"] < 0.03
    else:
        assert result.status == "degraded" and "from its reference" in result.verdict.reason


@pytest.mark.parametrize("lighter", [0.10, 0.15])
def test_300_s_with_a_lighter_balloon_structure(built_fmus, tmp_path, lighter):
    """10 % less structural mass: over 300 s the payload stays within 3 cm of its reference from 30 s on and the
    balloon's yaw within 1 degree after 60 s. 15 % less: from about 55 s a growing oscillation (period about 20 s)
    lifts the payload by tenths of a metre (docs/model.md, "Plant and model differ"): the run ends degraded."""
    result, d = judged_run(built_fmus, tmp_path, stop_time=300.0, **{"plant.balloon.mass": 3.6 * (1.0 - lighter)})
    assert d["time"][-1] == pytest.approx(300.0)
    if lighter < 0.12:
        assert result.status == "completed", (result.error, result.verdict.reasons)
        assert result.verdict.measured["tracking_max_settled_m"] < 0.03
        late = d["time"] >= 60.0
        assert np.degrees(np.abs(d["plant.balloon.psi"][late])).max() < 1.0
    else:
        assert result.status == "degraded" and result.verdict.measured["tracking_max_settled_m"] > 0.1


def test_a_commands_computation_time_delays_it_by_whole_steps(built_fmus, tmp_path):
    """timing.compute_time = budget, 0.12 s at 0.05 s steps: each command takes effect 3 steps (0.15 s) after its
    sample instead of one; the MPC models the delay, so the task is still done; a 1.5 s budget is late."""
    from orchestrator.results import read_results

    result, d = judged_run(built_fmus, tmp_path / "a", stop_time=40.0,
                           **{"mpc.timing.compute_time": "budget", "mpc.timing.compute_budget": 0.12})
    assert result.status == "completed", (result.error, result.verdict.reasons)
    t, ax = d["time"], d["mpc.ugv1.ax"]
    changed = t[1:][np.abs(np.diff(ax)) > 0]
    assert len(changed) >= 5 and np.allclose(np.mod(changed, 1.0), 0.15, atol=1e-9), changed
    late, _ = judged_run(built_fmus, tmp_path / "b", stop_time=12.0,
                         **{"mpc.timing.compute_time": "budget", "mpc.timing.compute_budget": 1.5})
    statuses = read_results(tmp_path / "b" / "run")["mpc.status"]
    assert 5.0 in statuses and late.status == "degraded" and "late" in late.verdict.reason


def test_a_reference_the_tethers_cannot_reach_is_refused_naming_the_waypoint(built_fmus, tmp_path):
    """1.4 m is above the highest payload 4 m tethers allow: L - l_P - R - R sin e = 4 - 1 - 1.1 - 0.55 = 1.35 m."""
    from cosim.parameters import PlantParams
    from cosim.mpc.reach import highest_payload, ring_radius

    assert highest_payload(PlantParams()) == pytest.approx(4.0 - 1.0 - 1.1 - 1.1 * 0.5, abs=1e-12)
    # the robots' ring with the payload on the ground: the paper's start, 3.95 m (balloon_app/scenarios)
    assert ring_radius(PlantParams(), 0.0) == pytest.approx(3.95, abs=0.005)
    waypoints = "mpc.reference.waypoints=0 0 0 0; 5 0.2 -0.2 0.4; 10 0 0 1.4"
    from orchestrator.errors import ScenarioError

    with pytest.raises(ScenarioError, match=r"refused at initialisation, before time 0: .*row 3 \(t = 10 s.*1\.350 m"):
        judged_run(built_fmus, tmp_path, stop_time=5.0, **dict([waypoints.split("=")]))  # cosim run: exit 2
    from balloon_app.build import pack_source
    from balloon_app.cli import main

    archive = pack_source(SCENARIO, built_fmus["BalloonPlant"].parent, tmp_path / "v.ssp")
    assert main(["validate", str(archive), "--set", waypoints]) == 2  # cosim validate refuses it: a user's error
    steep = "mpc.reference.waypoints=0 0 0 0; 5 0 0 1.3"  # reachable, with the tethers at 81 degrees
    assert main(["validate", str(archive), "--set", steep]) == 0
