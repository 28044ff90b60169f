"""Mecanum-wheel kinematics, shared by the robot's kinematic model (cosim.ugv) and its wheel chain (cosim.wheels).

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


def wheel_matrix_expression(params: UgvParams) -> ca.SX | ca.DM:
    """T_kin (4 x 3): wheel speeds [rad/s] from body velocity [vx, vy, wz] [m/s, m/s, rad/s]; numbers or symbols."""
    k = params.lx + params.ly
    rows = [ca.horzcat(1.0, -1.0, -k), ca.horzcat(1.0, 1.0, k), ca.horzcat(1.0, 1.0, -k), ca.horzcat(1.0, -1.0, k)]
    return ca.vertcat(*rows) / params.wheel_radius


def forward_matrix_expression(params: UgvParams) -> ca.SX | ca.DM:
    """Forward kinematics (3 x 4): body velocity from the four wheel speeds; numbers or symbols."""
    k = params.lx + params.ly
    rows = [ca.horzcat(1.0, 1.0, 1.0, 1.0), ca.horzcat(-1.0, 1.0, 1.0, -1.0),
            ca.horzcat(-1.0 / k, 1.0 / k, -1.0 / k, 1.0 / k)]
    return (params.wheel_radius / 4.0) * ca.vertcat(*rows)


def wheel_matrix(params: UgvParams) -> np.ndarray:
    """T_kin (4 x 3) for numeric parameters (see wheel_matrix_expression)."""
    return np.array(ca.DM(wheel_matrix_expression(params)))


def forward_matrix(params: UgvParams) -> np.ndarray:
    """Forward kinematics (3 x 4) for numeric parameters (see forward_matrix_expression)."""
    return np.array(ca.DM(forward_matrix_expression(params)))


def body_rotation(theta: ca.SX) -> ca.SX:
    """R_0i(theta): inertial planar vector into the UGV body frame."""
    c, s = ca.cos(theta), ca.sin(theta)
    return ca.vertcat(ca.horzcat(c, s), ca.horzcat(-s, c))
