"""Balloon + payload + robot tethers: the plant model, built once in CasADi.

Generalised coordinates (all SI, inertial frame, z up, ground at z = 0):

    q = [r_B (3), Theta_B (3), r_P (3)]     balloon centre [m], z-y-x Euler angles [rad],
                                             payload position [m]
    x = [q, dq]                              18 states

The payload is a point mass on an elastic string (it can rest on the ground
and its tether can go slack); its swing angles (phi_P, theta_P) of the paper
are outputs, defined by e_P = [-sin th, sin ph cos th, -cos ph cos th] for the
unit vector from the payload anchor to the payload. UGV i is described by
[x, y, vx, vy, ax, ay] (z = 0); the plant input ``ugv`` stacks them robot by
robot. ``wind`` is the air velocity [m/s].

Robot tethers: 'elastic' (unilateral spring-damper) or 'rigid' (the paper's
constraint K_i = |dr_i|^2 - l_R^2 = 0, enforced on acceleration level with
Baumgarte stabilisation; the tension is its Lagrange multiplier and may be
negative, i.e. the taut assumption is violated).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from . import bodies, forces
from .bodies import payload_anchor_body  # noqa: F401 - part of this module's interface
from .mechanics import constrained_accelerations, generalized_force, lagrange_equations
from .parameters import PlantParams, net_buoyancy
from .robot_layout import ANCHOR, robot_variables
from .rotations import euler_rate_matrix

UGV_FIELDS: tuple[str, ...] = ANCHOR
POSITION_NAMES: tuple[str, ...] = (
    "balloon.x", "balloon.y", "balloon.z", "balloon.phi", "balloon.theta", "balloon.psi",
    "payload.x", "payload.y", "payload.z",
)
RATE_NAMES: tuple[str, ...] = (
    "balloon.vx", "balloon.vy", "balloon.vz", "balloon.dphi", "balloon.dtheta", "balloon.dpsi",
    "payload.vx", "payload.vy", "payload.vz",
)
STATE_NAMES: tuple[str, ...] = POSITION_NAMES + RATE_NAMES
N_Q = len(POSITION_NAMES)
WIND_NAMES: tuple[str, ...] = ("wind.vx", "wind.vy", "wind.vz")

#: Unit and meaning of every plant signal; tether signals are listed once for tether "i".
_SIGNAL_INFO: dict[str, tuple[str, str]] = {
    "balloon.x": ("m", "balloon centre, inertial x"),
    "balloon.y": ("m", "balloon centre, inertial y"),
    "balloon.z": ("m", "balloon centre height above ground"),
    "balloon.phi": ("rad", "balloon roll (z-y-x Euler angles)"),
    "balloon.theta": ("rad", "balloon pitch (z-y-x Euler angles)"),
    "balloon.psi": ("rad", "balloon yaw (z-y-x Euler angles)"),
    "payload.x": ("m", "payload position, inertial x"),
    "payload.y": ("m", "payload position, inertial y"),
    "payload.z": ("m", "payload height above ground"),
    "balloon.vx": ("m/s", "balloon velocity, inertial x"),
    "balloon.vy": ("m/s", "balloon velocity, inertial y"),
    "balloon.vz": ("m/s", "balloon velocity, inertial z"),
    "balloon.dphi": ("rad/s", "balloon roll rate (Euler angle rate)"),
    "balloon.dtheta": ("rad/s", "balloon pitch rate (Euler angle rate)"),
    "balloon.dpsi": ("rad/s", "balloon yaw rate (Euler angle rate)"),
    "payload.vx": ("m/s", "payload velocity, inertial x"),
    "payload.vy": ("m/s", "payload velocity, inertial y"),
    "payload.vz": ("m/s", "payload velocity, inertial z"),
    "payload.phi": ("rad", "payload swing angle phi_P about x"),
    "payload.theta": ("rad", "payload swing angle theta_P about y"),
    "payload.dphi": ("rad/s", "payload swing rate dphi_P/dt"),
    "payload.dtheta": ("rad/s", "payload swing rate dtheta_P/dt"),
    "payload.tension": ("N", "payload tether tension (0 when slack)"),
    "ground.normal_force": ("N", "ground reaction on the payload"),
    "tether.tension": ("N", "robot tether tension (rigid model: negative means pushing)"),
    "tether.stretch": ("m", "tether length minus unstretched length (< 0: slack)"),
    "ugv.x": ("m", "UGV centre, inertial x"),
    "ugv.y": ("m", "UGV centre, inertial y"),
    "ugv.vx": ("m/s", "UGV velocity, inertial x"),
    "ugv.vy": ("m/s", "UGV velocity, inertial y"),
    "ugv.ax": ("m/s2", "UGV acceleration, inertial x (held over the step)"),
    "ugv.ay": ("m/s2", "UGV acceleration, inertial y (held over the step)"),
    "wind.vx": ("m/s", "wind velocity, inertial x"),
    "wind.vy": ("m/s", "wind velocity, inertial y"),
    "wind.vz": ("m/s", "wind velocity, inertial z"),
}


def signal_info(name: str) -> tuple[str, str]:
    """(unit, description) of a plant input or output, e.g. 'tether2.tension' -> ('N', ...)."""
    prefix, _, field_name = name.partition(".")
    generic = prefix.rstrip("0123456789")
    key = name if name in _SIGNAL_INFO else f"{generic}.{field_name}"
    unit, text = _SIGNAL_INFO[key]
    number = prefix[len(generic):]
    return unit, (f"{generic} {number}: {text}" if number else text)


def ugv_input_names(count: int) -> list[str]:
    """['ugv1.x', 'ugv1.y', ..., 'ugvN.ay']: the order of the plant's ``ugv`` input."""
    return robot_variables(count, UGV_FIELDS)


@dataclass(frozen=True)
class _Symbols:
    q: ca.SX
    dq: ca.SX
    ugv: ca.SX
    wind: ca.SX

    @property
    def x(self) -> ca.SX:
        return ca.vertcat(self.q, self.dq)

    def ugv_rate(self) -> ca.SX:
        """d/dt of the ugv input under constant acceleration: [vx, vy, ax, ay, 0, 0] per robot."""
        rows = []
        for i in range(self.ugv.shape[0] // 6):
            u = self.ugv[6 * i : 6 * i + 6]
            rows += [u[2], u[3], u[4], u[5], 0, 0]
        return ca.vertcat(*rows)

    def ugv_position(self, i: int) -> ca.SX:
        return ca.vertcat(self.ugv[6 * i], self.ugv[6 * i + 1], 0)

    def time_derivative(self, expr: ca.SX) -> ca.SX:
        """Total time derivative of expr(q, ugv) along dq and the UGV motion (no ddq terms)."""
        return ca.jtimes(expr, self.q, self.dq) + ca.jtimes(expr, self.ugv, self.ugv_rate())


class PlantModel:
    """Compiled plant: ``rhs(x, ugv, wind) -> xdot`` and ``outputs(x, ugv, wind) -> y``.

    Attributes:
        rhs, outputs: casadi.Function (SX), numeric or symbolic use.
        output_names: names of the entries of ``outputs``.
        static_residual: Function (q, ugv, wind, lam) -> (generalised force balance, constraint K_i)
            used by the equilibrium solver; ``lam`` is used only by the rigid model.
    """

    def __init__(self, params: PlantParams, parameters: ca.SX | None = None):
        """``parameters``: the vector of CasADi symbols that ``params`` holds in its fields, for a model
        whose parameters are inputs (the generated C of the native FMU): every Function then takes
        them as its last input ``p``. None: ``params`` holds numbers, built into the expressions."""
        self.params = params
        self._p = [] if parameters is None else [parameters]
        self._p_names = [] if parameters is None else ["p"]
        self.n = params.tethers.count
        self.rigid = params.tethers.model == "rigid"
        s = _Symbols(
            q=ca.SX.sym("q", N_Q),
            dq=ca.SX.sym("dq", N_Q),
            ugv=ca.SX.sym("ugv", 6 * self.n),
            wind=ca.SX.sym("wind", 3),
        )
        self._s = s
        self._build(s)

    # -- geometry and loads -----------------------------------------------------------------
    def _geometry(self, s: _Symbols) -> dict[str, object]:
        geo = bodies.balloon_points(self.params, s.q[0:3], s.q[3:6])
        geo["r_P"] = s.q[6:9]
        geo["omega_b"] = bodies.body_rates(s.q[3:6], s.dq[3:6])
        return geo

    def _kinetic_energy(self, s: _Symbols, geo: dict) -> ca.SX:
        return bodies.kinetic_energy(self.params, s.dq[0:3], geo["omega_b"], s.dq[6:9])

    def _balloon_and_payload_forces(self, s: _Symbols, geo: dict) -> tuple[ca.SX, dict[str, ca.SX]]:
        """Generalised force of everything except the robot tethers, and named force outputs."""
        p = self.params
        pl = p.payload
        q, dq = s.q, s.dq
        generalized = generalized_force(geo["r_B"], bodies.balloon_load(p, dq[0:3], s.wind), q)
        torque = bodies.balloon_torque(p, geo["omega_b"])
        generalized += ca.vertcat(ca.DM.zeros(3), euler_rate_matrix(q[3:6]).T @ torque, ca.DM.zeros(3))

        anchor = geo["payload_anchor"]
        d = geo["r_P"] - anchor
        length = ca.norm_2(d)
        direction = d / length
        tension = forces.unilateral_tension(
            length - pl.tether_length,
            ca.dot(direction, s.time_derivative(d)),
            pl.tether_stiffness,
            pl.tether_damping,
        )
        generalized += generalized_force(anchor, tension * direction, q)
        contact, normal = forces.ground_contact(
            geo["r_P"], dq[6:9], pl.ground_stiffness, pl.ground_damping, pl.ground_friction, pl.friction_slip_speed
        )
        f_payload = bodies.payload_load(p, dq[6:9], s.wind) - tension * direction + contact
        generalized += generalized_force(geo["r_P"], f_payload, q)
        return generalized, {"payload.tension": tension, "ground.normal_force": normal, "payload_direction": direction}

    def _tether_vectors(self, s: _Symbols, geo: dict) -> list[ca.SX]:
        """dr_i = r_i - (r_B + R_ib r_Bi^b): from anchor to UGV i [m] (paper eq. 5)."""
        return [s.ugv_position(i) - a for i, a in enumerate(geo["anchors"])]

    def _elastic_tethers(self, s: _Symbols, geo: dict) -> tuple[ca.SX, list[ca.SX]]:
        t = self.params.tethers
        generalized = ca.SX.zeros(N_Q)
        tensions = []
        for anchor, d in zip(geo["anchors"], self._tether_vectors(s, geo)):
            length = ca.norm_2(d)
            direction = d / length
            rate = ca.dot(direction, s.time_derivative(d))
            tension = forces.unilateral_tension(length - t.length, rate, t.stiffness, t.damping)
            generalized += generalized_force(anchor, tension * direction, s.q)
            tensions.append(tension)
        return generalized, tensions

    def _rigid_constraints(self, s: _Symbols, geo: dict) -> tuple[ca.SX, ca.SX, ca.SX]:
        """K_i = |dr_i|^2 - l_R^2, its Jacobian G = dK/dq and the acceleration-level bias c.

        G ddq = c with c = -(d/dt K_dot)|_{ddq=0} - 2 a K_dot - a^2 K (Baumgarte, rate a).
        """
        t = self.params.tethers
        k = ca.vertcat(*[ca.dot(d, d) - t.length**2 for d in self._tether_vectors(s, geo)])
        jac = ca.jacobian(k, s.q)
        k_dot = s.time_derivative(k)
        a = t.baumgarte_rate
        bias = -s.time_derivative(k_dot) - 2 * a * k_dot - a * a * k
        return k, jac, bias

    # -- assembly -------------------------------------------------------------------------
    def _build(self, s: _Symbols) -> None:
        geo = self._geometry(s)
        mass_matrix, rhs_free = lagrange_equations(self._kinetic_energy(s, geo), s.q, s.dq, ca.SX.zeros(N_Q))
        base_force, named = self._balloon_and_payload_forces(s, geo)
        vectors = self._tether_vectors(s, geo)
        stretch = [ca.norm_2(d) - self.params.tethers.length for d in vectors]
        lam = ca.SX.sym("lam", self.n)
        k, jac, bias = self._rigid_constraints(s, geo)
        if self.rigid:
            ddq, lam_dyn = constrained_accelerations(mass_matrix, rhs_free + base_force, jac, bias)
            tensions = [-2 * lam_dyn[i] * ca.norm_2(vectors[i]) for i in range(self.n)]
            static_force = base_force + jac.T @ lam
        else:
            tether_force, tensions = self._elastic_tethers(s, geo)
            ddq = ca.solve(mass_matrix, rhs_free + base_force + tether_force)
            static_force = base_force + tether_force

        xdot = ca.vertcat(s.dq, ddq)
        inputs, names = [s.x, s.ugv, s.wind, *self._p], ["x", "ugv", "wind", *self._p_names]
        self.rhs = ca.Function("plant_rhs", inputs, [xdot], names, ["xdot"])

        direction = named["payload_direction"]
        phi_p = ca.atan2(direction[1], -direction[2])
        theta_p = ca.asin(-direction[0])
        angle_rates = s.time_derivative(ca.vertcat(phi_p, theta_p))
        outputs = {
            **{name: s.x[i] for i, name in enumerate(STATE_NAMES)},
            "payload.phi": phi_p,
            "payload.theta": theta_p,
            "payload.dphi": angle_rates[0],
            "payload.dtheta": angle_rates[1],
            "payload.tension": named["payload.tension"],
            "ground.normal_force": named["ground.normal_force"],
        }
        for i in range(self.n):
            outputs[f"tether{i + 1}.tension"] = tensions[i]
            outputs[f"tether{i + 1}.stretch"] = stretch[i]
        self.output_names: list[str] = list(outputs)
        self.outputs = ca.Function("plant_outputs", inputs, [ca.vertcat(*outputs.values())], names, ["y"])
        static_residual = ca.substitute(static_force + rhs_free, s.dq, ca.DM.zeros(N_Q))
        self.static_residual = ca.Function(
            "plant_static", [s.q, s.ugv, s.wind, lam, *self._p], [static_residual, k],
            ["q", "ugv", "wind", "lam", *self._p_names], ["force", "K"]
        )
        self.payload_anchor = ca.Function("payload_anchor", [s.q, *self._p], [geo["payload_anchor"]])
        self.tether_anchors = ca.Function("tether_anchors", [s.q, *self._p], [ca.horzcat(*geo["anchors"])])
        self.clearances = ca.Function("plant_clearances", [s.q, s.ugv, *self._p], [self._clearances(s, geo)],
                                      ["q", "ugv", *self._p_names], ["c"])
        self.start_geometry = ca.Function("plant_start_geometry", [s.ugv, *self._p], [self._start_geometry(s)],
                                          ["ugv", *self._p_names], ["g"])

    def parameter_inputs(self) -> list[ca.SX]:
        """The extra last input of every Function: [p] for a model of symbolic parameters, else []."""
        return list(self._p)

    def _clearances(self, s: _Symbols, geo: dict) -> ca.SX:
        """[height of the balloon's bottom [m]; per robot: distance from the balloon's surface to its centre [m];
        per tether: the horizontal outwardness (anchor - centre) . (robot - anchor) [m^2], > 0 outwards]."""
        radius = self.params.balloon.radius
        centre = s.q[0:3]
        gaps = [ca.norm_2(centre - s.ugv_position(i)) - radius for i in range(self.n)]
        outward = [ca.dot(a[0:2] - centre[0:2], s.ugv_position(i)[0:2] - a[0:2]) for i, a in enumerate(geo["anchors"])]
        return ca.vertcat(centre[2] - radius, *gaps, *outward)

    def _start_geometry(self, s: _Symbols) -> ca.SX:
        """[net lift of the empty balloon [N]; payload weight [N]; winding number of the robots' order about their
        centre (1: the anchors' counter-clockwise order); per robot: its reach, distance from the centre minus the
        anchors' horizontal radius R cos e [m]; per pair i < k: their distance [m]]."""
        p = self.params
        xy = [s.ugv[6 * i: 6 * i + 2] for i in range(self.n)]
        centre = sum(xy[1:], xy[0]) / self.n
        offsets = [c - centre for c in xy]
        turns = 0
        for i in range(self.n):
            a, b = offsets[i], offsets[(i + 1) % self.n]
            angle = ca.atan2(a[0] * b[1] - a[1] * b[0], ca.dot(a, b))
            turns += ca.if_else(angle < 0, angle + 2 * np.pi, angle)
        reach = [ca.norm_2(o) - p.balloon.radius * ca.cos(p.tethers.attach_elevation) for o in offsets]
        pairs = [ca.norm_2(xy[i] - xy[k]) for i in range(self.n) for k in range(i + 1, self.n)]
        lift = net_buoyancy(p.balloon, p.environment)
        return ca.vertcat(lift, p.payload.mass * p.environment.g, turns / (2 * np.pi), *reach, *pairs)

    # -- numeric conveniences -------------------------------------------------------------
    def output_dict(self, x: np.ndarray, ugv: np.ndarray, wind: np.ndarray | None = None) -> dict[str, float]:
        """Outputs as a {name: value} dict at one state."""
        wind = np.zeros(3) if wind is None else wind
        values = np.asarray(self.outputs(x, ugv, wind)).ravel()
        return dict(zip(self.output_names, values.tolist()))
