"""Force elements of the plant: tethers, aerodynamic drag, ground contact.

Each function returns a symbolic CasADi expression; forces in N, inertial
frame, z up. They are the only place these laws are written.
"""

from __future__ import annotations

import casadi as ca

#: Speed [m/s] below which |v| is smoothed as sqrt(v.v + eps^2) (keeps drag differentiable at rest).
SPEED_EPSILON = 1e-6


def smooth_norm(v: ca.SX, eps: float = SPEED_EPSILON) -> ca.SX:
    """sqrt(v.v + eps^2): |v| with a continuous derivative at v = 0."""
    return ca.sqrt(ca.dot(v, v) + eps * eps)


def unilateral_tension(stretch: ca.SX, stretch_rate: ca.SX, stiffness: float, damping: float) -> ca.SX:
    """Tension of an elastic string [N]: it pulls, never pushes.

    T = max(0, k s + c ds/dt) while stretched (s > 0), T = 0 while slack (s <= 0),
    where s = |d| - l is the stretch [m] and ds/dt its rate [m/s].
    """
    taut = stretch > 0
    return taut * ca.fmax(0, stiffness * stretch + damping * stretch_rate)


def quadratic_drag(relative_velocity: ca.SX, rho: float, drag_coefficient: float, area: float) -> ca.SX:
    """F_D = -1/2 rho C_D A |v_rel| v_rel, v_rel = body velocity - wind velocity [N]."""
    return -0.5 * rho * drag_coefficient * area * smooth_norm(relative_velocity) * relative_velocity


def ground_contact(
    position: ca.SX,
    velocity: ca.SX,
    stiffness: float,
    damping: float,
    friction: float,
    slip_speed: float,
) -> tuple[ca.SX, ca.SX]:
    """Penalty contact of a point with the ground plane z = 0.

    Normal force N = max(0, -k z - c dz/dt) while z < 0, else 0 [N].
    Friction F_t = -mu N v_t / sqrt(|v_t|^2 + v_s^2): Coulomb's law with the
    tangential velocity v_t regularised below the slip speed v_s.
    Returns (force vector, N).
    """
    penetrating = position[2] < 0
    normal = penetrating * ca.fmax(0, -stiffness * position[2] - damping * velocity[2])
    tangential = ca.vertcat(velocity[0], velocity[1])
    friction_xy = -friction * normal * tangential / ca.sqrt(ca.dot(tangential, tangential) + slip_speed**2)
    return ca.vertcat(friction_xy, normal), normal
