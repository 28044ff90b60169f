"""The balloon and the payload as bodies: geometry, kinetic energy and applied loads.

Shared by the plant (payload on an elastic string, cosim.plant) and the MPC's
prediction model (payload as the paper's rigid pendulum, cosim.mpc.prediction),
which differ only in their generalised coordinates.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from . import forces
from .parameters import PlantParams, net_buoyancy
from .rotations import euler_rate_matrix, rotation_body_to_inertial


def tether_anchor_body(params: PlantParams, i: int) -> ca.SX | ca.DM:
    """Attachment point r_Bi^b of tether i (0-based) on the envelope, body frame [m].

    r_Bi^b = R [cos e cos a_i, cos e sin a_i, sin e], a_i = a_0 + 2 pi i/n,
    e the elevation above the equator (positive: upper hemisphere). Numbers or
    CasADi symbols as parameters.
    """
    t = params.tethers
    azimuth = t.azimuth_offset + 2.0 * np.pi * i / t.count
    e = t.attach_elevation
    return params.balloon.radius * ca.vertcat(ca.cos(e) * ca.cos(azimuth), ca.cos(e) * ca.sin(azimuth), ca.sin(e))


def payload_anchor_body(params: PlantParams) -> ca.SX | ca.DM:
    """Payload tether attachment r_BP^b = [0, 0, -R]: the bottom of the envelope [m]."""
    return ca.vertcat(0.0, 0.0, -params.balloon.radius)


def balloon_points(params: PlantParams, r_b: ca.SX, euler: ca.SX) -> dict[str, object]:
    """Inertial points of the balloon: centre, payload anchor, tether anchors (list) [m]."""
    rotation = rotation_body_to_inertial(euler)
    return {
        "r_B": r_b,
        "payload_anchor": r_b + rotation @ payload_anchor_body(params),
        "anchors": [r_b + rotation @ tether_anchor_body(params, i) for i in range(params.tethers.count)],
    }


def body_rates(euler: ca.SX, euler_rates: ca.SX) -> ca.SX:
    """Balloon body angular velocity omega_b = E(Theta) dTheta [rad/s]."""
    return euler_rate_matrix(euler) @ euler_rates


def translational_mass(params: PlantParams) -> float:
    """m_t = m_B + rho_g V + C_a rho_a V: structure, carried gas, added air mass [kg]."""
    b, env = params.balloon, params.environment
    return b.mass + env.rho_gas * b.volume + b.added_mass_coefficient * env.rho_air * b.volume


def shell_inertia(params: PlantParams) -> float:
    """I_s = 2/3 m_B R^2: thin spherical shell; the gas does not spin with it [kg m^2]."""
    return 2.0 / 3.0 * params.balloon.mass * params.balloon.radius**2


def kinetic_energy(params: PlantParams, v_b: ca.SX, omega_b: ca.SX, v_p: ca.SX) -> ca.SX:
    """T = 1/2 m_t |v_B|^2 + 1/2 I_s |w_b|^2 + 1/2 m_P |v_P|^2 [J]."""
    return 0.5 * (
        translational_mass(params) * ca.dot(v_b, v_b)
        + shell_inertia(params) * ca.dot(omega_b, omega_b)
        + params.payload.mass * ca.dot(v_p, v_p)
    )


def balloon_load(params: PlantParams, v_b: ca.SX, wind: ca.SX) -> ca.SX:
    """Force at the balloon centre: net buoyancy [0, 0, F_Bz] (paper eq. 1) plus drag [N]."""
    b, env = params.balloon, params.environment
    lift = net_buoyancy(b, env)
    return ca.vertcat(0, 0, lift) + forces.quadratic_drag(v_b - wind, env.rho_air, b.drag_coefficient, b.frontal_area)


def balloon_torque(params: PlantParams, omega_b: ca.SX) -> ca.SX:
    """Aerodynamic damping torque in the body frame, -c_rot w_b [N m]."""
    return -params.balloon.rotational_damping * omega_b


def payload_load(params: PlantParams, v_p: ca.SX, wind: ca.SX) -> ca.SX:
    """Force on the payload: weight and drag (not its string, not the ground) [N]."""
    pl, env = params.payload, params.environment
    drag = forces.quadratic_drag(v_p - wind, env.rho_air, pl.drag_coefficient, pl.frontal_area)
    return ca.vertcat(0, 0, -pl.mass * env.g) + drag
