"""Mecanum kinematics and the configuration kinematic model of one UGV."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.parameters import UgvParams
from cosim.mecanum import forward_matrix, wheel_matrix
from cosim.ugv import UgvModel


@pytest.fixture(scope="module")
def ugv() -> UgvModel:
    return UgvModel(UgvParams())


def wheels(ugv: UgvModel, theta: float, vx: float, vy: float, omega: float) -> np.ndarray:
    return np.asarray(ugv.wheel_speeds([0, 0, theta, vx, vy, omega])).ravel()


def test_pure_sideways_motion_gives_wheel_signs_minus_plus_plus_minus(ugv):
    assert np.sign(wheels(ugv, 0.0, 0.0, 0.2, 0.0)).tolist() == [-1, 1, 1, -1]


def test_forward_motion_turns_every_wheel_forward_at_v_over_r(ugv):
    assert wheels(ugv, 0.0, 0.2, 0.0, 0.0) == pytest.approx([0.2 / 0.05] * 4)


def test_pure_rotation_turns_left_wheels_back_and_right_wheels_forward(ugv):
    # Counter-clockwise yaw: the left side (FL, RL) rolls backwards.
    assert np.sign(wheels(ugv, 0.0, 0.0, 0.0, 0.5)).tolist() == [-1, 1, -1, 1]


def test_forward_kinematics_inverts_the_wheel_map():
    params = UgvParams(wheel_radius=0.04, lx=0.2, ly=0.13)
    v = np.array([0.3, -0.2, 0.7])
    assert forward_matrix(params) @ (wheel_matrix(params) @ v) == pytest.approx(v, abs=1e-14)
    assert forward_matrix(params) @ wheel_matrix(params) == pytest.approx(np.eye(3), abs=1e-14)


def test_heading_rotates_inertial_velocity_into_the_body_frame(ugv):
    # Facing +y (theta = 90 deg), an inertial +y velocity is body-forward.
    assert wheels(ugv, np.pi / 2, 0.0, 0.2, 0.0) == pytest.approx(wheels(ugv, 0.0, 0.2, 0.0, 0.0), abs=1e-12)


def test_odometry_recovers_inertial_velocity_from_wheels(ugv):
    x = [0.0, 0.0, 0.8, 0.12, -0.07, 0.3]
    v = np.asarray(ugv.odometry(x[2], ugv.wheel_speeds(x))).ravel()
    assert v == pytest.approx(x[3:], abs=1e-12)


def test_accelerations_are_clipped_to_their_limits(ugv):
    u = np.asarray(ugv.saturate([0.5, -0.02, -3.0])).ravel()
    assert u == pytest.approx([0.1, -0.02, -0.5])


def test_step_is_the_exact_double_integrator(ugv):
    x0 = np.array([1.0, 2.0, 0.1, 0.05, -0.02, 0.01])
    u = np.array([0.1, -0.1, 0.2])
    dt = 1.3
    x1 = np.asarray(ugv.step(x0, u, dt)).ravel()
    assert x1[:3] == pytest.approx(x0[:3] + x0[3:] * dt + 0.5 * u * dt**2)
    assert x1[3:] == pytest.approx(x0[3:] + u * dt)


def test_ugv_fmu_with_slip_moves_less_than_its_wheels_turn(built_fmus):
    """slip 0.25: pose, velocity and applied accelerations are 0.75 of the commanded motion, the
    wheel-speed references are those of the commanded motion (the wheels turn as commanded); slip 1 is refused
    at initialisation, naming it."""
    from fmpy import simulate_fmu

    from orchestrator.errors import FmuCallError
    from orchestrator.fmu import Fmu

    outputs = {}
    for slip in (0.0, 0.25):
        result = simulate_fmu(str(built_fmus["Ugv"]), stop_time=2.0, step_size=0.1, output_interval=0.1,
                              start_values={"x0": 1.0, "slip": slip, "ax": 0.1})
        outputs[slip] = {name: float(result[name][-1]) for name in result.dtype.names}
    moved = {s: o["x"] - 1.0 for s, o in outputs.items()}
    assert moved[0.0] == pytest.approx(0.5 * 0.1 * 2.0**2, rel=1e-12)
    assert moved[0.25] == pytest.approx(0.75 * moved[0.0], rel=1e-12)
    assert outputs[0.25]["vx"] == pytest.approx(0.75 * outputs[0.0]["vx"], rel=1e-12)
    assert outputs[0.25]["applied_ax"] == pytest.approx(0.075, rel=1e-12)
    assert outputs[0.25]["wheel_fl"] == outputs[0.0]["wheel_fl"]
    fmu = Fmu(built_fmus["Ugv"])
    instance = fmu.instantiate("ugv")
    instance.set_values({"slip": 1.0})
    instance.setup_experiment(0.0)
    instance.enter_initialization_mode()
    with pytest.raises(FmuCallError, match="slip = 1"):
        instance.exit_initialization_mode()
    instance.free()
    fmu.cleanup()
