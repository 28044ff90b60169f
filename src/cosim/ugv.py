"""Mecanum-wheel UGV: configuration kinematic model (paper eq. CKM).

State x_R = [x, y, theta, vx, vy, omega] (inertial position [m], heading [rad],
inertial velocity [m/s], yaw rate [rad/s]); input u = [ax, ay, alpha]
(inertial accelerations [m/s^2], yaw acceleration [rad/s^2]), each clipped to
its limit: dx_R/dt = [vx, vy, omega, sat(ax), sat(ay), sat(alpha)].

Body-frame velocity v^R = R_0i(theta) [vx, vy], R_0i = [[c, s], [-s, c]].
Wheel speeds (FL, FR, RL, RR) [rad/s], rollers towards the centre (Taheri et al. 2015),
k = lx + ly:

    w_FL = (vx - vy - k wz)/r,  w_FR = (vx + vy + k wz)/r,
    w_RL = (vx + vy - k wz)/r,  w_RR = (vx - vy + k wz)/r,

and the forward kinematics is its pseudo-inverse,
vx = r/4 (w_FL + w_FR + w_RL + w_RR), vy = r/4 (-w_FL + w_FR + w_RL - w_RR),
wz = r/(4k) (-w_FL + w_FR - w_RL + w_RR).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .parameters import UgvParams

UGV_STATE_NAMES: tuple[str, ...] = ("x", "y", "theta", "vx", "vy", "omega")
UGV_INPUT_NAMES: tuple[str, ...] = ("ax", "ay", "alpha")
WHEEL_NAMES: tuple[str, ...] = ("wheel_fl", "wheel_fr", "wheel_rl", "wheel_rr")


def wheel_matrix(params: UgvParams) -> np.ndarray:
    """T_kin (4 x 3): wheel speeds [rad/s] from body velocity [vx, vy, wz] [m/s, m/s, rad/s]."""
    k = params.lx + params.ly
    return (
        np.array(
            [
                [1.0, -1.0, -k],
                [1.0, 1.0, k],
                [1.0, 1.0, -k],
                [1.0, -1.0, k],
            ]
        )
        / params.wheel_radius
    )


def forward_matrix(params: UgvParams) -> np.ndarray:
    """Forward kinematics (3 x 4): body velocity from the four wheel speeds."""
    k = params.lx + params.ly
    r = params.wheel_radius
    return (r / 4.0) * np.array(
        [
            [1.0, 1.0, 1.0, 1.0],
            [-1.0, 1.0, 1.0, -1.0],
            [-1.0 / k, 1.0 / k, -1.0 / k, 1.0 / k],
        ]
    )


def body_rotation(theta: ca.SX) -> ca.SX:
    """R_0i(theta): inertial planar vector into the UGV body frame."""
    c, s = ca.cos(theta), ca.sin(theta)
    return ca.vertcat(ca.horzcat(c, s), ca.horzcat(-s, c))


class UgvModel:
    """Compiled CKM of one UGV.

    Functions (casadi, numeric or symbolic):
        saturate(u) -> u clipped to [-a_max, a_max]^2 x [-alpha_max, alpha_max]
        rhs(x, u) -> dx/dt
        step(x, u, dt) -> x after dt with u held constant (exact for the double integrator)
        wheel_speeds(x) -> [w_FL, w_FR, w_RL, w_RR] [rad/s]
        odometry(theta, wheels) -> inertial [vx, vy, omega] from wheel speeds
    """

    def __init__(self, params: UgvParams):
        self.params = params
        x = ca.SX.sym("x", 6)
        u = ca.SX.sym("u", 3)
        dt = ca.SX.sym("dt")
        limits = ca.DM([params.a_max, params.a_max, params.alpha_max])
        u_sat = ca.fmin(ca.fmax(u, -limits), limits)
        self.saturate = ca.Function("ugv_saturate", [u], [u_sat], ["u"], ["u_sat"])
        self.rhs = ca.Function("ugv_rhs", [x, u], [ca.vertcat(x[3:6], u_sat)], ["x", "u"], ["xdot"])
        position = x[0:3] + x[3:6] * dt + 0.5 * u_sat * dt**2
        self.step = ca.Function(
            "ugv_step", [x, u, dt], [ca.vertcat(position, x[3:6] + u_sat * dt)], ["x", "u", "dt"], ["x_next"]
        )
        body = body_rotation(x[2]) @ x[3:5]
        wheels = ca.DM(wheel_matrix(params)) @ ca.vertcat(body, x[5])
        self.wheel_speeds = ca.Function("ugv_wheel_speeds", [x], [wheels], ["x"], ["wheels"])
        theta = ca.SX.sym("theta")
        w = ca.SX.sym("w", 4)
        v_body = ca.DM(forward_matrix(params)) @ w
        v_inertial = body_rotation(theta).T @ v_body[0:2]
        self.odometry = ca.Function(
            "ugv_odometry", [theta, w], [ca.vertcat(v_inertial, v_body[2])], ["theta", "wheels"], ["v"]
        )
