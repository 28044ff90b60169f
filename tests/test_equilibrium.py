"""Static equilibrium: force balance, zero derivatives, and its geometry."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cosim.equilibrium import ugv_inputs_at_rest
from cosim.errors import EquilibriumError
from cosim.parameters import net_buoyancy
from cosim.simulate import ring_positions


def anchor_points(x: np.ndarray, params) -> np.ndarray:
    """Tether anchors in the inertial frame, from the paper's description: on the sphere,
    30 deg above the equator, 120 deg apart, tether 1 at body azimuth 0 (n x 3) [m]."""
    t = params.tethers
    az = t.azimuth_offset + np.arange(t.count) * 2 * np.pi / t.count
    e = t.attach_elevation
    body = params.balloon.radius * np.column_stack([np.cos(e) * np.cos(az), np.cos(e) * np.sin(az), np.sin(e) * np.ones_like(az)])
    rotation = Rotation.from_euler("ZYX", [x[5], x[4], x[3]])
    return x[0:3] + rotation.apply(body)


@pytest.mark.parametrize("solver_name", ["elastic_solver", "rigid_solver"])
def test_derivatives_vanish_at_equilibrium(request, solver_name, hanging_ring):
    solver = request.getfixturevalue(solver_name)
    eq = solver.solve(hanging_ring)
    xdot = np.asarray(solver.model.rhs(eq.x, ugv_inputs_at_rest(hanging_ring), np.zeros(3))).ravel()
    assert np.abs(xdot).max() < 1e-9


@pytest.mark.parametrize("solver_name", ["elastic_solver", "rigid_solver"])
def test_vertical_tensions_carry_net_buoyancy_minus_payload_weight(request, solver_name, hanging_ring):
    solver = request.getfixturevalue(solver_name)
    params = solver.model.params
    eq = solver.solve(hanging_ring)
    assert not eq.payload_on_ground
    anchors = anchor_points(eq.x, params)
    ugv = np.column_stack([hanging_ring, np.zeros(3)])
    directions = (ugv - anchors) / np.linalg.norm(ugv - anchors, axis=1, keepdims=True)
    tensions = np.array([eq.outputs[f"tether{i}.tension"] for i in (1, 2, 3)])
    downward_pull = -(tensions * directions[:, 2]).sum()
    expected = net_buoyancy(params.balloon, params.environment) - params.payload.mass * params.environment.g
    assert downward_pull == pytest.approx(expected, rel=1e-9)
    assert eq.outputs["payload.tension"] == pytest.approx(params.payload.mass * params.environment.g, rel=1e-9)
    # Horizontal components cancel.
    assert np.abs((tensions[:, None] * directions[:, :2]).sum(0)).max() < 1e-9


def test_symmetric_ring_gives_level_balloon_and_equal_tensions(elastic_solver, hanging_ring):
    eq = elastic_solver.solve(hanging_ring)
    assert np.abs(eq.x[3:6]).max() < 1e-9
    tensions = [eq.outputs[f"tether{i}.tension"] for i in (1, 2, 3)]
    assert np.ptp(tensions) < 1e-9


@pytest.mark.parametrize("solver_name", ["elastic_solver", "rigid_solver"])
def test_moving_all_ugvs_by_a_vector_moves_the_rest_state_by_it(request, solver_name, hanging_ring):
    solver = request.getfixturevalue(solver_name)
    shift = np.array([0.7, -0.3])
    before = solver.solve(hanging_ring).x
    after = solver.solve(hanging_ring + shift).x
    expected = before.copy()
    expected[[0, 1, 6, 7]] += np.tile(shift, 2)
    assert np.abs(after - expected).max() < 1e-8


def test_moving_ugvs_apart_lowers_the_payload(elastic_solver):
    heights = [elastic_solver.solve(ring_positions(r)).x[8] for r in (3.4, 3.5, 3.6, 3.7)]
    assert np.all(np.diff(heights) < -0.05)


def test_far_apart_ugvs_leave_the_payload_resting_on_the_ground(elastic_solver):
    params = elastic_solver.model.params
    eq = elastic_solver.solve(ring_positions(4.2))
    assert eq.payload_on_ground
    weight = params.payload.mass * params.environment.g
    assert eq.outputs["payload.tension"] == 0.0  # slack
    assert eq.outputs["ground.normal_force"] == pytest.approx(weight, rel=1e-9)
    assert -1e-3 < eq.x[8] < 0.0  # penetration = weight / ground stiffness


def test_payload_partly_carried_by_the_ground(elastic_solver):
    params = elastic_solver.model.params
    eq = elastic_solver.solve(ring_positions(3.95))
    weight = params.payload.mass * params.environment.g
    assert eq.payload_on_ground
    assert 0 < eq.outputs["payload.tension"] < weight
    assert eq.outputs["payload.tension"] + eq.outputs["ground.normal_force"] == pytest.approx(weight, rel=1e-9)


def test_rigid_and_elastic_rest_tensions_agree(elastic_solver, rigid_solver, hanging_ring):
    elastic = elastic_solver.solve(hanging_ring).outputs
    rigid = rigid_solver.solve(hanging_ring).outputs
    for i in (1, 2, 3):
        # Stretch ~1 mm over 4 m changes the geometry by ~1e-3 relative.
        assert elastic[f"tether{i}.tension"] == pytest.approx(rigid[f"tether{i}.tension"], rel=2e-3)
    assert abs(rigid["tether1.stretch"]) < 1e-12


def test_steady_wind_pushes_balloon_and_payload_downwind(elastic_solver, hanging_ring):
    calm = elastic_solver.solve(hanging_ring).x
    windy = elastic_solver.solve(hanging_ring, wind=np.array([1.0, 0.0, 0.0])).x
    assert windy[0] > calm[0] + 1e-4
    assert windy[6] > calm[6] + 1e-4


def test_ugvs_out_of_reach_are_refused(elastic_solver):
    with pytest.raises(EquilibriumError, match="too far for tethers of length"):
        elastic_solver.solve(ring_positions(6.0))
