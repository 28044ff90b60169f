"""Attitude kinematics of the balloon, symbolic (CasADi) and numeric alike.

Euler angles Theta_B = [phi, theta, psi] (roll, pitch, yaw) in the z-y-x
sequence: R_ib = Rz(psi) Ry(theta) Rx(phi) maps body-frame vectors into the
inertial frame (z up). The paper's R_0b (inertial to body) is R_ib^T.
"""

from __future__ import annotations

import casadi as ca


def rotation_body_to_inertial(euler: ca.SX) -> ca.SX:
    """R_ib(phi, theta, psi) = Rz(psi) Ry(theta) Rx(phi), a 3x3 rotation."""
    phi, theta, psi = euler[0], euler[1], euler[2]
    cf, sf = ca.cos(phi), ca.sin(phi)
    ct, st = ca.cos(theta), ca.sin(theta)
    cp, sp = ca.cos(psi), ca.sin(psi)
    return ca.vertcat(
        ca.horzcat(cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf),
        ca.horzcat(sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf),
        ca.horzcat(-st, ct * sf, ct * cf),
    )


def euler_rate_matrix(euler: ca.SX) -> ca.SX:
    """E(phi, theta) with omega_b = E dTheta (body-frame angular velocity, rad/s)."""
    phi, theta = euler[0], euler[1]
    cf, sf = ca.cos(phi), ca.sin(phi)
    ct, st = ca.cos(theta), ca.sin(theta)
    return ca.vertcat(
        ca.horzcat(1, 0, -st),
        ca.horzcat(0, cf, sf * ct),
        ca.horzcat(0, -sf, cf * ct),
    )
