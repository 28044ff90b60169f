"""Ugv.fmu with drive = "wheels": the paper's chain (references every command period, PI wheel loops, motor lag,
slip, odometry) against expectations derived from that chain, and in the paper's closed loop."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu

from cosim.parameters import UgvParams

SCENARIO = Path(__file__).resolve().parent.parent / "balloon_app" / "scenarios" / "paper_closed_loop.toml"
PERIOD = 0.05  # [s]: the default wheel.command_period
ROBOTS = (1, 2, 3)


def open_loop(fmu: Path, **values):
    return simulate_fmu(str(fmu), stop_time=2.0, step_size=0.05, output_interval=0.05,
                        start_values={"drive": "wheels", **values})


@pytest.mark.parametrize("slip", [0.0, 0.1])
@pytest.mark.parametrize("axis", ["x", "y"])
def test_a_constant_command_is_followed_one_command_period_late(built_fmus, slip, axis):
    """Under a = 0.1 m/s2 from rest the commanded velocity is a t; the references taken at k T (T = 50 ms) are
    a k T, and the PI loops (bandwidth ~100 rad/s) settle on each within the period: at t = 2 s the wheels run at
    a (2 - T) (the odometry's velocity) and the robot at (1 - slip) times that."""
    r = open_loop(built_fmus["Ugv"], **{f"a{axis}": 0.1, "slip": slip})
    a, t_end = 0.1, 2.0
    assert r[f"v{axis}"][-1] == pytest.approx(a * (t_end - PERIOD), rel=1e-3)
    assert r[f"true_v{axis}"][-1] == pytest.approx((1 - slip) * r[f"v{axis}"][-1], rel=1e-12)
    moved = r[f"true_{axis}"][-1] - r[f"true_{axis}"][0]
    assert moved == pytest.approx((1 - slip) * (r[axis][-1] - r[axis][0]), rel=1e-9)  # the odometry misses the slip
    assert r[axis][-1] - r[axis][0] == pytest.approx(0.5 * a * (t_end - PERIOD) ** 2, rel=0.03)
    wheel_speed = a * (t_end - PERIOD) / UgvParams().wheel_radius  # every wheel turns at v / r, +-1 by its roller
    assert np.abs([r[w][-1] for w in ("wheel_fl", "wheel_fr", "wheel_rl", "wheel_rr")]) == pytest.approx(
        [wheel_speed] * 4, rel=1e-9)


def test_the_kinematic_drive_reports_the_true_motion(built_fmus):
    r = simulate_fmu(str(built_fmus["Ugv"]), stop_time=1.0, step_size=0.05, start_values={"ax": 0.1, "slip": 0.2})
    for name in ("x", "y", "theta", "vx", "vy", "omega"):
        assert np.array_equal(r[name], r[f"true_{name}"])
    assert r["vx"][-1] == pytest.approx(0.8 * 0.1 * 1.0, rel=1e-12)  # exact double integrator, slipped


def test_a_yaw_command_turns_the_robot_and_its_wheels_oppositely(built_fmus):
    r = open_loop(built_fmus["Ugv"], alpha=0.2)
    omega = 0.2 * (2.0 - PERIOD)
    assert r["omega"][-1] == pytest.approx(omega, rel=1e-3) and r["true_theta"][-1] > 0.3
    assert r["wheel_fl"][-1] == pytest.approx(-r["wheel_fr"][-1], rel=1e-9)


def run_paper(built_fmus, folder: Path, slip: float, feedback: str, stop_time: float = 40.0):
    """The paper's task with wheels on every robot; ``feedback``: "odometry" (the robots' reports, the shipped
    connections) or "true" (the MPC reads true_*, as from a motion-capture system)."""
    from balloon_app.build import pack_source
    from orchestrator.results import read_results
    from orchestrator.run import RunOptions, run

    text = SCENARIO.read_text()
    if feedback == "true":
        odometry = 'match = "ugv{i}.* -> mpc.ugv{i}.*"'  # the shipped template: the robots' reports
        if odometry not in text:
            raise AssertionError(f"{odometry} is not in the paper's scenario: the true-pose variant would not differ")
        text = text.replace(odometry, 'match = "ugv{i}.true_* -> mpc.ugv{i}.*"')
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "paper.toml").write_text(text)
    archive = pack_source(folder / "paper.toml", built_fmus["BalloonPlant"].parent, folder / "paper.ssp")
    overrides = {f"ugv{i}.{k}": v for i in ROBOTS for k, v in (("drive", "wheels"), ("slip", slip))}
    result = run(archive, RunOptions(out=folder / "run", stop_time=stop_time, overrides=overrides))
    assert result.status == "completed", result.error
    return read_results(folder / "run")


def test_the_papers_task_runs_with_wheels_in_the_loop(built_fmus, tmp_path):
    d = run_paper(built_fmus, tmp_path, 0.0, "odometry")
    t = d["time"]
    window = (t >= 30.0) & (t <= 40.0)
    error = np.sqrt(sum((d[f"plant.payload.{a}"] - d[f"mpc.ref.{a}"]) ** 2 for a in "xyz"))
    assert error[window].max() < 0.03  # the paper's 3 cm
    for i in ROBOTS:  # without slip the odometry is the truth
        assert np.abs(d[f"ugv{i}.x"] - d[f"ugv{i}.true_x"]).max() < 1e-9
    assert min(d[f"plant.tether{i}.tension"].min() for i in ROBOTS) > 0.0


def test_with_slip_the_mpc_fed_the_true_pose_still_tracks(built_fmus, tmp_path):
    """5 % slip: the odometry drifts from the truth (by centimetres), the plant moves with the truth; an MPC fed
    the true pose keeps the paper's 3 cm (one fed the odometry does not: docs/results.md)."""
    d = run_paper(built_fmus, tmp_path, 0.05, "true")
    t = d["time"]
    error = np.sqrt(sum((d[f"plant.payload.{a}"] - d[f"mpc.ref.{a}"]) ** 2 for a in "xyz"))
    assert error[(t >= 30.0) & (t <= 40.0)].max() < 0.03
    drift = max(np.hypot(d[f"ugv{i}.x"] - d[f"ugv{i}.true_x"], d[f"ugv{i}.y"] - d[f"ugv{i}.true_y"]).max() for i in ROBOTS)
    assert drift > 0.02  # the odometry is centimetres off: the test's premise
