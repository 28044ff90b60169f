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
from .rest_state import find_root
from .robot_layout import robot_name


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

    def _solve(self, name: str, guess: np.ndarray, ugv: np.ndarray, wind: np.ndarray) -> np.ndarray | None:
        """The root of configuration ``name``'s residuals from ``guess`` (cosim.rest_state: the search the native
        plant runs, written once in C), or None."""
        function = self.residuals[name]

        def residual(z):
            r, jacobian = function(z, ugv, wind)
            return np.asarray(r).ravel(), np.asarray(jacobian)

        return find_root(residual, guess)

    def solve(self, ugv_xy: np.ndarray, wind: np.ndarray | None = None) -> Equilibrium:
        """Rest state for UGVs standing at ``ugv_xy`` (n x 2) [m] in a steady ``wind`` [m/s]."""
        ugv = ugv_inputs_at_rest(ugv_xy)
        if ugv.size != 6 * self.model.n:
            raise EquilibriumError(f"got {ugv.size // 6} UGV positions, the plant has {self.model.n} tethers")
        wind = np.zeros(3) if wind is None else np.asarray(wind, dtype=float)
        xy = ugv.reshape(-1, 6)[:, :2]
        refused = start_problems(self.model, xy)
        if refused:
            raise EquilibriumError("no taut static equilibrium: " + "; ".join(refused))
        rejected: list[str] = []
        for turns in range(self.model.n):
            guess = self.initial_guess(ugv, turns)
            for name in ("hanging", "resting"):
                z = self._solve(name, guess, ugv, wind)
                if z is None:
                    continue
                x = np.concatenate([z[:N_Q], np.zeros(N_Q)])
                outputs = self.model.output_dict(x, ugv, wind)
                on_ground = outputs["ground.normal_force"] > 0.0
                if on_ground != (name == "resting"):
                    continue
                problems = physical_problems(self.model, x, outputs, xy)
                if not problems:
                    return Equilibrium(x=x, outputs=outputs, payload_on_ground=on_ground)
                rejected += problems
        found = f"; the rest states found are not physical: {rejected[0]}" if rejected else ""
        raise EquilibriumError(
            f"no taut static equilibrium found for UGVs at {np.round(xy, 4).tolist()} m{found}"
        )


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


def start_problems(model: PlantModel, ugv_xy: np.ndarray) -> list[str]:
    """Why robots at ``ugv_xy`` [m] (n x 2) cannot hold the balloon in a taut equilibrium (empty if they may).

    From model.start_geometry (the same Function the native FMU compiles): robots closer than
    2 x limits.robot_radius, robots not in the anchors' counter-clockwise order (winding number
    not 1), a payload weight not below the net lift, a robot beyond a tether's reach.
    """
    p, n = model.params, model.n
    xy = np.asarray(ugv_xy, dtype=float).reshape(-1, 2)
    g = np.asarray(model.start_geometry(ugv_inputs_at_rest(xy))).ravel()
    lift, weight, winding, reach, pairs = g[0], g[1], g[2], g[3:3 + n], g[3 + n:]
    problems = []
    gap = 2.0 * p.limits.robot_radius
    pair = 0
    for i in range(n):
        for k in range(i + 1, n):
            if pairs[pair] < gap:
                problems.append(f"{robot_name(i + 1)} and {robot_name(k + 1)} stand {pairs[pair]:.3f} m apart, closer "
                                f"than two robots can ({gap:g} m = 2 x limits.robot_radius)")
            pair += 1
    if n >= 3 and abs(winding - 1.0) > 1e-6:
        problems.append(_order_problem(xy))
    if weight >= lift:
        problems.append(f"the payload's weight {weight:.3g} N is not less than the balloon's net lift {lift:.3g} N: "
                        "nothing is left to hold the tethers taut")
    far = int(np.argmax(reach))
    if reach[far] >= p.tethers.length:
        radius_cos_e = p.balloon.radius * np.cos(p.tethers.attach_elevation)
        problems.append(f"{robot_name(far + 1)} stands {reach[far] + radius_cos_e:.3f} m from the robots' centre: "
                        f"too far for tethers of length {p.tethers.length:g} m")
    return problems


def _order_problem(xy: np.ndarray) -> str:
    """The robots' counter-clockwise order about their centre, in words."""
    n = len(xy)
    offset = xy - xy.mean(axis=0)
    by_azimuth = list(np.argsort(np.arctan2(offset[:, 1], offset[:, 0])))
    first = by_azimuth.index(0)
    seen = ", ".join(robot_name(k + 1) for k in by_azimuth[first:] + by_azimuth[:first])
    return (f"counter-clockwise around their centre the robots stand in the order {seen}, but the tether anchors "
            f"run {robot_name(1)}..{robot_name(n)}: no yaw of the balloon lets each tether leave its anchor outwards "
            "to its robot")


def clearances(model: PlantModel, x: np.ndarray, ugv_xy: np.ndarray) -> np.ndarray:
    """model.clearances of the state x for robots at ugv_xy (see PlantModel._clearances)."""
    return np.asarray(model.clearances(x[:N_Q], ugv_inputs_at_rest(ugv_xy))).ravel()


def limit_problems(model: PlantModel, x: np.ndarray, outputs: dict[str, float], ugv_xy: np.ndarray,
                   c: np.ndarray | None = None) -> list[str]:
    """What makes the state ``x`` non-physical at any time, in words and numbers (empty: within the limits).

    Checked (model.clearances and the outputs): the balloon's bottom above the ground, the
    balloon's surface at least limits.robot_radius from every robot's centre, every tether's
    tension and stretch within limits.max_tension and limits.max_stretch.
    """
    limits, n = model.params.limits, model.n
    c = clearances(model, x, ugv_xy) if c is None else c
    problems = []
    if c[0] < 0.0:
        problems.append(f"balloon below the ground: its bottom at z = {c[0]:.3f} m")
    for i in range(n):
        if c[1 + i] < limits.robot_radius:
            problems.append(f"balloon inside {robot_name(i + 1)}: its surface {c[1 + i]:.3f} m from the robot's centre "
                            f"(limits.robot_radius {limits.robot_radius:g} m)")
        tension, stretch = outputs[f"tether{i + 1}.tension"], outputs[f"tether{i + 1}.stretch"]
        if tension > limits.max_tension:
            problems.append(f"tether{i + 1}.tension = {tension:.4g} N above limits.max_tension {limits.max_tension:g} N")
        if stretch > limits.max_stretch:
            problems.append(f"tether{i + 1}.stretch = {stretch:.4g} m above limits.max_stretch {limits.max_stretch:g} m")
    return problems


def physical_problems(model: PlantModel, x: np.ndarray, outputs: dict[str, float], ugv_xy: np.ndarray) -> list[str]:
    """What makes ``x`` unfit as a taut rest state (empty: fit): the limits, and every tether taut and
    leaving its anchor outwards (the horizontal direction to its robot points away from the balloon's axis)."""
    n = model.n
    c = clearances(model, x, ugv_xy)
    problems = limit_problems(model, x, outputs, ugv_xy, c)
    for i in range(n):
        tension = outputs[f"tether{i + 1}.tension"]
        if not tension > 0.0:
            problems.append(f"tether{i + 1} slack ({tension:.3g} N)")
        if c[1 + n + i] < 0.0:
            problems.append(f"tether{i + 1} runs from its anchor inwards, under the balloon, to {robot_name(i + 1)}")
    return problems


def static_equilibrium(model: PlantModel, ugv_xy: np.ndarray, wind: np.ndarray | None = None) -> Equilibrium:
    """Rest state of ``model`` for UGVs at ``ugv_xy`` (see EquilibriumSolver.solve)."""
    return EquilibriumSolver(model).solve(ugv_xy, wind)
