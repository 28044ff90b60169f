"""Static equilibrium of the plant for given UGV positions.

Unknowns: q = [r_B, Theta_B, r_P] (and, for rigid tethers, the multipliers).
Equations: the generalised force balance at rest, Q(q) = 0 (plus K_i(q) = 0
for rigid tethers). Two configurations are tried in turn:

1. hanging: the payload is in the air; all nine force equations hold;
2. resting: the payload sits on the ground directly below its anchor (static
   friction holds it there), which replaces its two horizontal force
   equations by x_P = x_anchor, y_P = y_anchor.

The first whose payload really is where it assumes (off the ground, or on it)
is returned.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.optimize import least_squares

from .errors import EquilibriumError
from .parameters import net_buoyancy
from .plant import N_Q, PlantModel

#: A solution is accepted when every residual is below this (N, N m or m^2).
RESIDUAL_TOLERANCE = 1e-8


@dataclass(frozen=True)
class Equilibrium:
    """A rest state of the plant."""

    x: np.ndarray  # full state [q, dq] with dq = 0
    outputs: dict[str, float]  # plant outputs at that state (tensions etc.)
    payload_on_ground: bool


def ugv_inputs_at_rest(positions_xy: np.ndarray) -> np.ndarray:
    """Plant ``ugv`` input for robots standing still at ``positions_xy`` (shape (n, 2)) [m]."""
    positions_xy = np.asarray(positions_xy, dtype=float).reshape(-1, 2)
    ugv = np.zeros((positions_xy.shape[0], 6))
    ugv[:, 0:2] = positions_xy
    return ugv.ravel()


class EquilibriumSolver:
    """Finds rest states of one PlantModel; builds its residual functions once."""

    def __init__(self, model: PlantModel):
        self.model = model
        n = model.n
        q = ca.SX.sym("q", N_Q)
        lam = ca.SX.sym("lam", n)
        ugv = ca.SX.sym("ugv", 6 * n)
        wind = ca.SX.sym("wind", 3)
        force, k = model.static_residual(q, ugv, wind, lam)
        anchor = model.payload_anchor(q)
        resting = ca.vertcat(force[:6], q[6] - anchor[0], q[7] - anchor[1], force[8])
        unknowns = ca.vertcat(q, lam) if model.rigid else q
        extra = [k] if model.rigid else []
        self._residuals = {}
        for name, equations in (("hanging", force), ("resting", resting)):
            residual = ca.vertcat(equations, *extra)
            self._residuals[name] = ca.Function(
                name, [unknowns, ugv, wind], [residual, ca.jacobian(residual, unknowns)]
            )

    def initial_guess(self, ugv: np.ndarray) -> np.ndarray:
        """Balloon centred over the robots, tethers taut and stretched by their estimated load.

        (A guess exactly at the unstretched length would sit on the kink of the
        unilateral tension law, where its derivative is zero.)
        """
        p = self.model.params
        env, radius, e = p.environment, p.balloon.radius, p.tethers.attach_elevation
        xy = ugv.reshape(-1, 6)[:, 0:2]
        centre = xy.mean(axis=0)
        reach = np.linalg.norm(xy - centre, axis=1).mean() - radius * np.cos(e)
        if reach >= p.tethers.length:
            raise EquilibriumError(
                f"UGVs stand {reach + radius * np.cos(e):.3f} m from their centre on average: "
                f"too far apart for tethers of length {p.tethers.length} m"
            )
        height = np.sqrt(p.tethers.length**2 - reach**2)
        load = max(net_buoyancy(p.balloon, env) - p.payload.mass * env.g, 1e-3) / self.model.n
        stretch = 0.0 if self.model.rigid else load * p.tethers.length / height / p.tethers.stiffness
        z_b = np.sqrt((p.tethers.length + stretch) ** 2 - reach**2) - radius * np.sin(e)
        hang = p.payload.tether_length + p.payload.mass * env.g / p.payload.tether_stiffness
        q = np.zeros(N_Q)
        q[0:3] = [centre[0], centre[1], z_b]
        q[6:9] = [centre[0], centre[1], z_b - radius - hang]
        return q

    def _solve(self, name: str, guess: np.ndarray, ugv: np.ndarray, wind: np.ndarray) -> np.ndarray | None:
        function = self._residuals[name]

        def residual(z):
            return np.asarray(function(z, ugv, wind)[0]).ravel()

        def jacobian(z):
            return np.asarray(function(z, ugv, wind)[1])

        result = least_squares(residual, guess, jac=jacobian, xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=200)
        if np.max(np.abs(result.fun)) > RESIDUAL_TOLERANCE:
            return None
        return result.x

    def solve(self, ugv_xy: np.ndarray, wind: np.ndarray | None = None) -> Equilibrium:
        """Rest state for UGVs standing at ``ugv_xy`` (n x 2) [m] in a steady ``wind`` [m/s]."""
        ugv = ugv_inputs_at_rest(ugv_xy)
        if ugv.size != 6 * self.model.n:
            raise EquilibriumError(f"got {ugv.size // 6} UGV positions, the plant has {self.model.n} tethers")
        wind = np.zeros(3) if wind is None else np.asarray(wind, dtype=float)
        q0 = self.initial_guess(ugv)
        guess = np.concatenate([q0, -np.ones(self.model.n)]) if self.model.rigid else q0
        for name in ("hanging", "resting"):
            z = self._solve(name, guess, ugv, wind)
            if z is None:
                continue
            x = np.concatenate([z[:N_Q], np.zeros(N_Q)])
            outputs = self.model.output_dict(x, ugv, wind)
            on_ground = outputs["ground.normal_force"] > 0.0
            if on_ground == (name == "resting"):
                return Equilibrium(x=x, outputs=outputs, payload_on_ground=on_ground)
        raise EquilibriumError(
            f"no static equilibrium found for UGVs at {np.round(ugv.reshape(-1, 6)[:, :2], 4).tolist()} m"
        )


def static_equilibrium(model: PlantModel, ugv_xy: np.ndarray, wind: np.ndarray | None = None) -> Equilibrium:
    """Rest state of ``model`` for UGVs at ``ugv_xy`` (see EquilibriumSolver.solve)."""
    return EquilibriumSolver(model).solve(ugv_xy, wind)
