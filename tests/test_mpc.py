"""The MPC: its prediction model against the plant, its linearisation, and the closed loop."""

from __future__ import annotations

import json

import casadi as ca
import numpy as np
import pytest

from cosim.controller_status import ControllerStatus
from cosim.equilibrium import EquilibriumSolver
from cosim.errors import ParameterError
from cosim.mpc.controller import MpcController, MpcSettings
from cosim.mpc.discretise import zoh_batch
from cosim.mpc.prediction import PredictionModel
from cosim.parameters import PlantParams, TetherParams, UgvParams
from cosim.plant import PlantModel
from cosim.simulate import ring_positions

from .test_jacobians import finite_difference_jacobian

RING = ring_positions(3.5)


@pytest.fixture(scope="module")
def model() -> PredictionModel:
    return PredictionModel(PlantParams(), UgvParams())


@pytest.fixture(scope="module")
def rest_state():
    """The rigid plant's rest state mapped into the MPC's 34 states, and its tensions."""
    eq = EquilibriumSolver(PlantModel(PlantParams(tethers=TetherParams(model="rigid")))).solve(RING)
    x = np.zeros(34)
    x[0:6] = eq.x[0:6]
    x[6], x[7] = eq.outputs["payload.phi"], eq.outputs["payload.theta"]
    for i in range(3):
        x[16 + 6 * i], x[17 + 6 * i] = RING[i]
    u = np.zeros(12)
    u[0:3] = [eq.outputs[f"tether{i}.tension"] for i in (1, 2, 3)]
    return x, u, eq


def test_prediction_model_rests_where_the_plant_rests(model, rest_state):
    x, u, eq = rest_state
    assert np.abs(np.asarray(model.ode(x, u, np.zeros(3)))).max() < 1e-9
    # Same payload position as the plant's pendulum (the plant's string stretches by m g / k).
    stretch = 9.81 / PlantParams().payload.tether_stiffness
    assert np.asarray(model.output(x)).ravel()[2] == pytest.approx(eq.x[8] + stretch, abs=1e-9)
    assert np.asarray(model.tether_lengths_sq(x)).ravel() == pytest.approx([4.0**2] * 3, rel=1e-9)


def test_constraint_and_dynamics_jacobians_match_finite_differences(model, rest_state):
    x, u, _ = rest_state
    x = x + np.random.default_rng(3).normal(scale=1e-3, size=34)
    xs, us = ca.SX.sym("x", 34), ca.SX.sym("u", 12)
    for expression, f in (
        (model.tether_lengths_sq(xs), lambda z: np.asarray(model.tether_lengths_sq(z[:34])).ravel()),
        (model.ode(xs, us, np.zeros(3)), lambda z: np.asarray(model.ode(z[:34], z[34:], np.zeros(3))).ravel()),
        (model.output(xs), lambda z: np.asarray(model.output(z[:34])).ravel()),
    ):
        symbolic = np.asarray(ca.Function("jacobian_check", [xs, us], [ca.jacobian(expression, ca.vertcat(xs, us))])(x, u))
        numeric = finite_difference_jacobian(f, np.concatenate([x, u]))
        assert np.abs(symbolic - numeric).max() < 1e-6 * max(np.abs(symbolic).max(), 1.0)


def test_linearised_model_follows_the_nonlinear_one_for_small_inputs(model, rest_state):
    x0, u0, _ = rest_state
    xs, us = ca.SX.sym("x", 34), ca.SX.sym("u", 12)
    f = model.ode(xs, us, np.zeros(3))
    jac = ca.Function("linearisation", [xs, us], [ca.jacobian(f, xs), ca.jacobian(f, us)])
    a_c, b_c = (np.asarray(m) for m in jac(x0, u0))
    a_d, b_d, _ = (m[0] for m in zoh_batch(a_c[None], b_c[None], np.zeros((1, 34)), 1.0))
    du = np.zeros(12)
    du[3] = du[6] = du[9] = 0.01  # all UGVs accelerate along +x at 0.01 m/s^2
    du[0:3] = [0.05, -0.02, -0.02]
    x_lin, x_non = x0.copy(), x0.copy()
    payload_lin, payload_non = [], []
    for _ in range(6):
        x_lin = x0 + a_d @ (x_lin - x0) + b_d @ du
        x_non = np.asarray(model.step(x_non, u0 + du, np.zeros(3))).ravel()
        payload_lin.append(np.asarray(model.output(x_lin)).ravel()[0:3])
        payload_non.append(np.asarray(model.output(x_non)).ravel()[0:3])
    moved = np.abs(np.array(payload_non) - np.asarray(model.output(x0)).ravel()[0:3]).max()
    assert moved > 5e-3
    assert np.abs(np.array(payload_lin) - np.array(payload_non)).max() < 0.05 * moved


@pytest.mark.parametrize("formulation", ["ltv", "nmpc"])
def test_one_solve_respects_bounds_and_previews_the_reference(rest_state, formulation):
    x, _, _ = rest_state
    controller = MpcController(PlantParams(), UgvParams(), MpcSettings(formulation=formulation))
    references = np.tile([0.2, -0.2, 0.6], (15, 1))
    result = controller.solve(x, references)
    assert result.status == 0, result.message
    assert np.abs(result.accelerations[:, 0:2]).max() <= 0.1 + 1e-9
    assert np.all(result.accelerations[:, 2] == 0.0)
    assert np.allclose(controller.predicted_outputs()[-1, 0:3], [0.2, -0.2, 0.6], atol=0.02)
    assert controller.plan_u[:, 0:3].min() >= 1.0 - 1e-6  # tensions stay above min_tension


def test_failed_solve_falls_back_without_nan(rest_state):
    x, _, _ = rest_state
    controller = MpcController(PlantParams(), UgvParams(), MpcSettings(formulation="ltv"))
    bad = x.copy()
    bad[16] = np.nan  # a measurement gone bad
    result = controller.solve(bad, np.zeros((15, 3)))
    assert result.status == 2 and np.all(np.isfinite(result.accelerations))
    assert controller.solve(x, np.zeros((15, 3))).status == 0
    result = controller.solve(bad, np.zeros((15, 3)))
    assert result.status == 1 and np.all(np.isfinite(result.accelerations))


def test_paper_scenario_closed_loop_with_ltv(built_fmus, tmp_path):
    """The paper's closed-loop transport (Results, Simulation) co-simulated with the LTV-MPC."""
    from pathlib import Path

    from balloon_app.build import pack_source
    from orchestrator.results import read_results
    from orchestrator.run import RunOptions, run

    source = Path(__file__).resolve().parent.parent / "balloon_app" / "scenarios" / "paper_closed_loop.toml"
    archive = pack_source(source, built_fmus["BalloonPlant"].parent, tmp_path / "paper.ssp")
    result = run(archive, RunOptions(out=tmp_path / "run"))
    assert result.status == "completed"
    d = read_results(tmp_path / "run")
    t = d["time"]
    settled = t >= 30.0
    error = np.sqrt(sum((d[f"plant.payload.{a}"] - d[f"mpc.ref.{a}"]) ** 2 for a in "xyz"))
    assert error[settled].max() < 0.03  # payload within 3 cm of r_P = [1, -1, 0.1] from 30 s on
    assert max(np.abs(d["plant.payload.dphi"][settled]).max(), np.abs(d["plant.payload.dtheta"][settled]).max()) < 0.02
    accelerations = np.column_stack([d[f"ugv{i}.applied_a{a}"] for i in (1, 2, 3) for a in "xy"])
    assert np.abs(accelerations).max() <= 0.1 + 1e-12
    assert min(d[f"plant.tether{i}.tension"].min() for i in (1, 2, 3)) > 0.0  # never slack
    assert set(d["mpc.status"]) == {0.0}
    meta = json.loads((tmp_path / "run" / "metadata.json").read_text())
    assert meta["component_steps"]["mpc"] == 0.05  # Mpc.fmu communicates every base step, samples every 1 s


def _planned(rest_state, references, **options):
    """The ltv plan (states x_1..x_N, outputs) of one solve from the paper's start."""
    x, _, _ = rest_state
    controller = MpcController(PlantParams(), UgvParams(), MpcSettings(formulation="ltv", **options))
    result = controller.solve(x, np.tile(references, (15, 1)))
    assert result.status == 0, result.message
    return controller, controller.plan_x, controller.predicted_outputs()


def test_payload_height_bound_caps_the_plan(rest_state):
    """A reference 0.5 m above the payload with a ceiling 0.2 m above it: the planned payload
    stays below the ceiling (a soft bound, kept when a plan can keep it), where without the
    ceiling it rises past it."""
    x, _, _ = rest_state
    z0 = float(np.asarray(PredictionModel(PlantParams(), UgvParams()).output(x)).ravel()[2])
    reference = [0.0, 0.0, z0 + 0.5]
    _, _, free = _planned(rest_state, reference)
    assert free[:, 2].max() > z0 + 0.25
    _, _, capped = _planned(rest_state, reference, payload_max_z=z0 + 0.2)
    assert capped[:, 2].max() <= z0 + 0.2 + 1e-4
    assert capped[-1, 2] > z0 + 0.15  # it still goes up to the ceiling


def test_ugv_workspace_bound_holds_in_the_plan(rest_state):
    """The payload pulled 0.5 m towards UGV 1 (at x = 3.5 m) moves it outwards past 3.8 m;
    with max_ugv_position = 3.7 m no planned UGV coordinate leaves the workspace."""
    controller, free, _ = _planned(rest_state, [0.5, 0.0, 0.4])
    positions = controller.qp_constants.position_index
    assert np.abs(free[:, positions]).max() > 3.8
    controller, bounded, _ = _planned(rest_state, [0.5, 0.0, 0.4], max_ugv_position=3.7)
    assert np.abs(bounded[:, positions]).max() <= 3.7 + 1e-6


def test_settings_refuse_an_empty_payload_height_range():
    with pytest.raises(ParameterError, match="payload_min_z"):
        MpcSettings(payload_min_z=1.0, payload_max_z=0.5)


def test_nmpc_converges_to_the_nonlinear_solution_near_rest(rest_state):
    """A small reference step from rest: the SQP's shooting gaps fall below 1e-9 (the nonlinear
    dynamics hold) within 30 iterations, and the plan then satisfies the nonlinear model: a
    rollout of its inputs through RK4 reproduces its states."""
    x, _, _ = rest_state
    settings = MpcSettings(formulation="nmpc", max_iterations=30, defect_tolerance=1e-9)
    controller = MpcController(PlantParams(), UgvParams(), settings)
    result = controller.solve(x, np.tile([0.05, -0.05, 0.45], (15, 1)))
    assert result.status == 0 and result.message.startswith("converged"), result.message
    rollout = controller.rollout(controller.reduce(x), controller.plan_u, np.zeros(3))
    assert np.abs(rollout - controller.plan_x).max() < 1e-7


def test_a_first_sample_whose_nominal_rollout_runs_away_still_plans(built_fmus, tmp_path):
    """A balloon 0.2 kg lighter than its model: the first sample's rollout under held tensions ran away to NaN
    (with a disturbance estimate of 1e-8 N: chaotic) and the robots were braked for a whole second (status 2).
    The held state is then the nominal trajectory. (nmpc, whose SQP starts from such rollouts at every sample,
    still falls back at some samples of this far-off model: a known limit.)"""
    kind = "ltv"
    from pathlib import Path

    from balloon_app.build import pack_source
    from orchestrator.results import read_results
    from orchestrator.run import RunOptions, run

    source = Path(__file__).resolve().parent.parent / "balloon_app" / "scenarios" / "paper_closed_loop.toml"
    archive = pack_source(source, built_fmus["BalloonPlant"].parent, tmp_path / "paper.ssp")
    overrides = {"mpc.balloon.mass": 0.3, "plant.balloon.mass": 0.5, "mpc.controller.kind": kind}
    assert run(archive, RunOptions(out=tmp_path / "run", stop_time=3.0, overrides=overrides)).status == "completed"
    assert set(read_results(tmp_path / "run")["mpc.status"]) == {0.0}


def _closed_loop_on_the_model(controller: MpcController, x: np.ndarray, seconds: int) -> list:
    """Each sample's MpcResult over ``seconds`` of the paper's reference, the plant the prediction model itself
    (the plan's first interval rolled out through the nonlinear shooting, the headings held)."""
    from cosim.reference import PAPER_WAYPOINTS, WaypointTable

    table, results = WaypointTable.parse(PAPER_WAYPOINTS), []
    for second in range(seconds):
        results.append(controller.solve(x, table.at(second + np.arange(1, controller.settings.horizon + 1))))
        reached = controller.rollout(controller.reduce(x, controller.estimate), controller.plan_u, np.zeros(3))[0]
        x = x.copy()
        x[controller.kept] = reached[:controller.n_kept]
    return results


@pytest.mark.parametrize("formulation, options, seconds", [("ltv", {}, 8), ("nmpc", {}, 8),
                                                           ("ltv", {"min_tension": 20.0}, 1)])
def test_a_sample_allocates_nothing(rest_state, formulation, options, seconds):
    """DAQP takes its workspace from an arena in the controller's preallocated work (csrc/mpc_arena.h): over a
    closed loop no QP allocation falls back to the heap; nor in the largest QP, every tension row soft
    (min_tension above what the balloon's lift allows: status soft_bounds; one sample, the plan's tensions
    would not hold the model's tethers taut)."""
    x, _, _ = rest_state
    controller = MpcController(PlantParams(), UgvParams(), MpcSettings(formulation=formulation, **options))
    results = _closed_loop_on_the_model(controller, x, seconds)
    expected = ControllerStatus.SOFT_BOUNDS if options else ControllerStatus.OK
    assert [r.status for r in results] == [expected] * seconds, [r.message for r in results]
    assert [r.heap_allocations for r in results] == [0] * seconds


@pytest.mark.parametrize("formulation", ["ltv", "nmpc"])
def test_a_spent_time_budget_ends_the_solve_honestly(rest_state, formulation):
    """mpc.time_budget: with a budget no QP can keep (1 ns) the sample falls back and says why (braking at the
    first sample, the shifted plan later); with none the same samples solve."""
    x, _, _ = rest_state
    controller = MpcController(PlantParams(), UgvParams(), MpcSettings(formulation=formulation, time_budget=1e-9))
    first = controller.solve(x, np.tile([0.1, -0.1, 0.5], (15, 1)))
    assert first.status == ControllerStatus.STOPPING and first.out_of_time, first.message
    assert "time budget" in first.message
    controller.core.config.settings.time_budget = 0.0
    assert controller.solve(x, np.tile([0.1, -0.1, 0.5], (15, 1))).status == ControllerStatus.OK
    controller.core.config.settings.time_budget = 1e-9
    later = controller.solve(x, np.tile([0.1, -0.1, 0.5], (15, 1)))
    assert later.status == ControllerStatus.FALLBACK and "time budget" in later.message, later.message
