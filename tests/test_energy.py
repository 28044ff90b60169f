"""Energy conservation of the conservative plant (drag off, undamped elastic tethers).

The energy is computed here from the simulated outputs alone, with the
textbook expressions; the dynamics are built from forces and a Lagrangian,
so agreement checks the mass matrix, the Coriolis terms and every force
Jacobian together.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy.spatial.transform import Rotation

from cosim.equilibrium import EquilibriumSolver
from cosim.parameters import UgvParams
from cosim.plant import PlantModel
from cosim.simulate import simulate

from .support import conservative


def body_rates(result, eps: float = 1e-6) -> np.ndarray:
    """Balloon body angular velocity [rad/s] from Euler angles and their rates,
    by differentiating the rotation matrix: [w]x = R^T dR/dt (z-y-x sequence)."""
    angles = np.column_stack([result["balloon.psi"], result["balloon.theta"], result["balloon.phi"]])
    rates = np.column_stack([result["balloon.dpsi"], result["balloon.dtheta"], result["balloon.dphi"]])
    r_plus = Rotation.from_euler("ZYX", angles + eps * rates).as_matrix()
    r_minus = Rotation.from_euler("ZYX", angles - eps * rates).as_matrix()
    r = Rotation.from_euler("ZYX", angles).as_matrix()
    skew = np.einsum("nji,njk->nik", r, (r_plus - r_minus) / (2 * eps))
    return np.column_stack([skew[:, 2, 1], skew[:, 0, 2], skew[:, 1, 0]])


def total_energy(result, params) -> np.ndarray:
    """Kinetic + gravity/buoyancy potential + spring energy [J] along a result."""
    b, pl, t, env = params.balloon, params.payload, params.tethers, params.environment
    m_translation = b.mass + env.rho_gas * b.volume + b.added_mass_coefficient * env.rho_air * b.volume
    shell_inertia = 2.0 / 3.0 * b.mass * b.radius**2
    v_b = np.column_stack([result[f"balloon.v{a}"] for a in "xyz"])
    v_p = np.column_stack([result[f"payload.v{a}"] for a in "xyz"])
    w = body_rates(result)
    kinetic = 0.5 * (m_translation * (v_b**2).sum(1) + shell_inertia * (w**2).sum(1) + pl.mass * (v_p**2).sum(1))
    lift = (env.rho_air - env.rho_gas) * b.volume * env.g - b.mass * env.g
    potential = -lift * result["balloon.z"] + pl.mass * env.g * result["payload.z"]
    springs = sum(0.5 * t.stiffness * np.maximum(result[f"tether{i + 1}.stretch"], 0) ** 2 for i in range(t.count))
    springs = springs + 0.5 * result["payload.tension"] ** 2 / pl.tether_stiffness
    return kinetic + potential + springs


def test_energy_is_conserved_over_60_s(elastic_params, hanging_ring):
    # Soft tethers (1 kN/m, ~5 mm static stretch) so that the swinging payload never slackens them.
    params = conservative(replace(elastic_params, tethers=replace(elastic_params.tethers, stiffness=1000.0)))
    model = PlantModel(params)
    x0 = EquilibriumSolver(model).solve(hanging_ring).x.copy()
    # Swing the payload 0.15 m sideways about its anchor (tether length kept) and give it a push.
    anchor = np.asarray(model.payload_anchor(x0[:9])).ravel()
    hang = x0[6:9] - anchor
    x0[6:9] = anchor + Rotation.from_rotvec([0.15, 0.0, 0.0]).apply(hang)
    x0[15:18] = [0.05, 0.0, 0.0]

    result = simulate(params, UgvParams(), hanging_ring, lambda t, s: np.zeros((3, 3)), t_end=60.0, x0=x0)

    tensions = np.column_stack([result[f"tether{i}.tension"] for i in (1, 2, 3)] + [result["payload.tension"]])
    assert tensions.min() > 0.0, "precondition: every tether stays taut (no switching)"
    energy = total_energy(result, params)
    swing_energy = params.payload.mass * params.environment.g * (result["payload.z"].max() - result["payload.z"].min())
    assert swing_energy > 0.05  # the test excites a real motion (J)
    drift = np.abs(energy - energy[0]).max()
    assert drift < 1e-5 * swing_energy, f"energy drift {drift:.3g} J of {swing_energy:.3g} J motion"
