"""Static equilibrium of the plant for given UGV positions.

Unknowns: q = [r_B, Theta_B, r_P] (and, for rigid tethers, the multipliers).
Equations: the generalised force balance at rest, Q(q) = 0 (plus K_i(q) = 0
for rigid tethers). Two configurations are tried in turn:

1. hanging: the payload is in the air; all nine force equations hold;
2. resting: the payload sits on the ground directly below its anchor (static
   friction holds it there), which replaces its two horizontal force
   equations by x_P = x_anchor, y_P = y_anchor.

The balloon's yaw is guessed so that each anchor faces its own robot (the
circular mean of robot azimuth minus anchor azimuth about the formation's
centre); the other n - 1 yaws a turn of 2 pi / n apart are tried next. A
solution is accepted only if it is physical (``physical_problems``): every
tether taut and within the limits, the balloon above the ground and clear of
the robots, each tether leaving its anchor outwards. Before solving, starts
that cannot have a taut equilibrium are refused with the reason in numbers
(``start_problems``): robots on top of each other, a payload heavier than the
net lift, robots too far apart for the tethers.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .errors import EquilibriumError
from .parameters import PlantParams, net_buoyancy
from .plant import N_Q, PlantModel
from .rest_state import RestLimits, rest_search
from .rest_state import limit_problems as rest_limit_problems
from .rest_state import start_problems as rest_start_problems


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
    """Finds rest states of one PlantModel; builds its residual and guess functions once.

    The Functions (``residuals``, ``guess``) take the model's parameter input last when
    the model's parameters are symbols: the native BalloonPlant.fmu compiles these same
    Functions and runs the same search in C (fmus/native/c/plant.c).
    """

    def __init__(self, model: PlantModel):
        self.model = model
        n = model.n
        extra = model.parameter_inputs()
        names = ["p"] if extra else []
        q = ca.SX.sym("q", N_Q)
        lam = ca.SX.sym("lam", n)
        ugv = ca.SX.sym("ugv", 6 * n)
        wind = ca.SX.sym("wind", 3)
        turns = ca.SX.sym("turns")
        force, k = model.static_residual(q, ugv, wind, lam, *extra)
        anchor = model.payload_anchor(q, *extra)
        resting = ca.vertcat(force[:6], q[6] - anchor[0], q[7] - anchor[1], force[8])
        unknowns = ca.vertcat(q, lam) if model.rigid else q
        constraints = [k] if model.rigid else []
        self.residuals: dict[str, ca.Function] = {}
        for name, equations in (("hanging", force), ("resting", resting)):
            residual = ca.vertcat(equations, *constraints)
            self.residuals[name] = ca.Function(f"plant_{name}", [unknowns, ugv, wind, *extra],
                                               [residual, ca.jacobian(residual, unknowns)],
                                               ["z", "ugv", "wind", *names], ["r", "J"])
        guess = self._guess_expression(ugv, turns)
        if model.rigid:
            guess = ca.vertcat(guess, -ca.DM.ones(n))
        self.guess = ca.Function("plant_guess", [ugv, turns, *extra], [guess], ["ugv", "turns", *names], ["z0"])

    def _guess_expression(self, ugv: ca.SX, turns: ca.SX) -> ca.SX:
        """Balloon centred over the robots at the yaw facing each anchor to its robot (plus ``turns``
        turns of 2 pi / n), tethers taut and stretched by their estimated load.

        (A guess exactly at the unstretched length would sit on the kink of the
        unilateral tension law, where its derivative is zero.)
        """
        p, n = self.model.params, self.model.n
        env, radius, e = p.environment, p.balloon.radius, p.tethers.attach_elevation
        xy = [ugv[6 * i: 6 * i + 2] for i in range(n)]
        centre = sum(xy[1:], xy[0]) / n
        reach = sum(ca.norm_2(c - centre) for c in xy) / n - radius * ca.cos(e)
        height = ca.sqrt(p.tethers.length**2 - reach**2)
        load = ca.fmax(net_buoyancy(p.balloon, env) - p.payload.mass * env.g, 1e-3) / n
        stretch = 0.0 if self.model.rigid else load * p.tethers.length / height / p.tethers.stiffness
        z_b = ca.sqrt((p.tethers.length + stretch) ** 2 - reach**2) - radius * ca.sin(e)
        hang = p.payload.tether_length + p.payload.mass * env.g / p.payload.tether_stiffness
        yaw = facing_yaw_expression(xy, p) + 2.0 * np.pi * turns / n
        return ca.vertcat(centre[0], centre[1], z_b, 0.0, 0.0, yaw, centre[0], centre[1], z_b - radius - hang)

    def initial_guess(self, ugv: np.ndarray, yaw_turns: int = 0) -> np.ndarray:
        """The start of the search (numeric model): q, and for rigid tethers the multipliers."""
        return np.asarray(self.guess(ugv, yaw_turns)).ravel()

    def _residual(self, name: str, ugv: np.ndarray, wind: np.ndarray):
        """r(z), J(z) of configuration ``name``'s residuals for the robots' inputs ``ugv``, in ``wind``."""
        function = self.residuals[name]

        def residual(z):
            r, jacobian = function(z, ugv, wind)
            return np.asarray(r).ravel(), np.asarray(jacobian)

        return residual

    def solve(self, ugv_xy: np.ndarray, wind: np.ndarray | None = None) -> Equilibrium:
        """Rest state for UGVs standing at ``ugv_xy`` (n x 2) [m] in a steady ``wind`` [m/s] (the search of
        csrc/rest_search.c, the one the native plant runs: cosim.rest_state.rest_search)."""
        ugv = ugv_inputs_at_rest(ugv_xy)
        if ugv.size != 6 * self.model.n:
            raise EquilibriumError(f"got {ugv.size // 6} UGV positions, the plant has {self.model.n} tethers")
        wind = np.zeros(3) if wind is None else np.asarray(wind, dtype=float)
        xy = ugv.reshape(-1, 6)[:, :2]
        refused = start_problems(self.model, xy)
        if refused:
            raise EquilibriumError("no taut static equilibrium: " + "; ".join(refused))
        n = self.model.n

        def state(z: np.ndarray) -> np.ndarray:
            return np.concatenate([z[:N_Q], np.zeros(N_Q)])

        def examine(z: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
            x = state(z)
            outputs = self.model.output_dict(x, ugv, wind)
            return outputs["ground.normal_force"], clearances(self.model, x, xy), tensions_stretches(outputs, n)

        z, rejected = rest_search(n, self.guess.size1_out(0), lambda turns: self.initial_guess(ugv, turns),
                                  (self._residual("hanging", ugv, wind), self._residual("resting", ugv, wind)),
                                  examine, rest_limits(self.model.params))
        if z is None:
            found = f"; the rest states found are not physical: {rejected}" if rejected else ""
            raise EquilibriumError(f"no taut static equilibrium found for UGVs at {np.round(xy, 4).tolist()} m{found}")
        x = state(z)
        outputs = self.model.output_dict(x, ugv, wind)
        return Equilibrium(x=x, outputs=outputs, payload_on_ground=outputs["ground.normal_force"] > 0.0)


def facing_yaw_expression(xy: list, params: PlantParams) -> ca.SX:
    """Balloon yaw [rad] turning each tether anchor's azimuth onto its robot's, about the robots' centre.

    psi = arg sum_i exp(j (alpha_i - beta_i)): alpha_i the azimuth of robot i seen from
    the centre, beta_i = a_0 + 2 pi (i - 1)/n that of anchor i in the body frame.
    ``xy``: the robots' positions, one 2-vector each (numbers or symbols).
    """
    n = len(xy)
    centre = sum(xy[1:], xy[0]) / n
    sines, cosines = 0, 0
    for i, c in enumerate(xy):
        alpha = ca.atan2(c[1] - centre[1], c[0] - centre[0])
        beta = params.tethers.azimuth_offset + 2.0 * np.pi * i / params.tethers.count
        sines += ca.sin(alpha - beta)
        cosines += ca.cos(alpha - beta)
    return ca.atan2(sines, cosines)


def rest_limits(params: PlantParams) -> RestLimits:
    """The limits and reach the rest-state decisions check against (cosim.rest_state.RestLimits)."""
    limits = params.limits
    return RestLimits(limits.robot_radius, limits.max_tension, limits.max_stretch, params.tethers.length,
                      params.balloon.radius * float(np.cos(params.tethers.attach_elevation)))


def start_problems(model: PlantModel, ugv_xy: np.ndarray) -> list[str]:
    """Why robots at ``ugv_xy`` [m] (n x 2) cannot hold the balloon in a taut equilibrium (empty if they may).

    From model.start_geometry (the same Function the native FMU compiles), decided by csrc/rest_search.c:
    robots closer than 2 x limits.robot_radius, robots not in the anchors' counter-clockwise order (winding
    number not 1), a payload weight not below the net lift, a robot beyond a tether's reach.
    """
    xy = np.asarray(ugv_xy, dtype=float).reshape(-1, 2)
    geometry = np.asarray(model.start_geometry(ugv_inputs_at_rest(xy))).ravel()
    return rest_start_problems(model.n, geometry, xy, rest_limits(model.params))


def clearances(model: PlantModel, x: np.ndarray, ugv_xy: np.ndarray) -> np.ndarray:
    """model.clearances of the state x for robots at ugv_xy (see PlantModel._clearances)."""
    return np.asarray(model.clearances(x[:N_Q], ugv_inputs_at_rest(ugv_xy))).ravel()


def tensions_stretches(outputs: dict[str, float], n: int) -> np.ndarray:
    """Each tether's tension [N] and stretch [m] from the plant's outputs, (2 n,) in the order the C decisions take."""
    return np.array([outputs[f"tether{i + 1}.{q}"] for i in range(n) for q in ("tension", "stretch")])


def _problems(model: PlantModel, x: np.ndarray, outputs: dict[str, float], ugv_xy: np.ndarray,
              at_rest: bool) -> list[str]:
    return rest_limit_problems(model.n, clearances(model, x, ugv_xy), tensions_stretches(outputs, model.n),
                               rest_limits(model.params), at_rest)


def limit_problems(model: PlantModel, x: np.ndarray, outputs: dict[str, float], ugv_xy: np.ndarray) -> list[str]:
    """What makes the state ``x`` non-physical at any time, in words and numbers (empty: within the limits),
    decided by csrc/rest_search.c: the balloon's bottom above the ground, the balloon's surface at least
    limits.robot_radius from every robot's centre, every tether's tension and stretch within limits.max_tension
    and limits.max_stretch."""
    return _problems(model, x, outputs, ugv_xy, at_rest=False)


def physical_problems(model: PlantModel, x: np.ndarray, outputs: dict[str, float], ugv_xy: np.ndarray) -> list[str]:
    """What makes ``x`` unfit as a taut rest state (empty: fit): the limits, and every tether taut and
    leaving its anchor outwards (the horizontal direction to its robot points away from the balloon's axis)."""
    return _problems(model, x, outputs, ugv_xy, at_rest=True)


def static_equilibrium(model: PlantModel, ugv_xy: np.ndarray, wind: np.ndarray | None = None) -> Equilibrium:
    """Rest state of ``model`` for UGVs at ``ugv_xy`` (see EquilibriumSolver.solve)."""
    return EquilibriumSolver(model).solve(ugv_xy, wind)
