"""The MPC's prediction model: the paper's balloon-payload system with the UGV tensions as inputs.

States (34, paper eqs. 5 and 6):

    x = [x_BP, x_R1, x_R2, x_R3]
    x_BP = [r_B (3), Theta_B (3), Theta_P (2), dr_B (3), dTheta_B (3), dTheta_P (2)]
    x_Ri = [x_i, y_i, theta_i, vx_i, vy_i, omega_i]

Inputs (12): u = [u_v, u_R], u_v = [|T_1|, |T_2|, |T_3|] [N] (the virtual inputs of the
paper), u_R = [ax_1, ay_1, alpha_1, ..., alpha_3] [m/s^2, rad/s^2].
Outputs (5): y = [r_P, dTheta_P]. Tether constraint K_i = |dr_i|^2 (eq. 7).

Disturbances (9, beyond the paper): d = [F_B (3) [N], tau_B (3) [N m], F_P (3) [N]], a
constant force on the balloon's centre (inertial frame), a torque on the balloon (body
frame) and a force on the payload (inertial frame): what the offset-free MPC estimates
(cosim.mpc.disturbance). The ``*_disturbed`` Functions take d as a last input; the
others have d = 0. With taut tethers only five combinations of them move anything (the
rest the tensions take up); the observer estimates those.

The payload is the paper's rigid pendulum r_P = r_B + R_ib r_BP^b + l_P e_P(Theta_P)
(eq. 3), with e_P = [-sin th, sin ph cos th, -cos ph cos th] as in the plant's
outputs; bodies, loads and the Lagrangian assembly are the plant's (cosim.bodies,
cosim.mechanics), so both models compute from the same equations.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import casadi as ca
import numpy as np

from .. import bodies
from ..robot_layout import COMMAND, MOTION
from ..mechanics import generalized_force, lagrange_equations
from ..parameters import PlantParams, UgvParams
from ..rotations import euler_rate_matrix
from .parametric import parameter_vector

#: Each robot's block of the state, in order (x_Ri of the module docstring): as measured.
UGV_STATE_FIELDS: tuple[str, ...] = MOTION
#: Each robot's block of the inputs after the tensions: ax, ay [m/s^2], alpha [rad/s^2].
UGV_INPUT_FIELDS: tuple[str, ...] = COMMAND
#: The disturbance forces d [N] (the module docstring), in order.
DISTURBANCE_FIELDS: tuple[str, ...] = ("balloon.fx", "balloon.fy", "balloon.fz", "balloon.tx", "balloon.ty", "balloon.tz",
                                       "payload.fx", "payload.fy", "payload.fz")


@dataclass(frozen=True)
class StateLayout:
    """Where each quantity sits in the prediction state x and the inputs u (the module docstring's layout)."""

    n_ugv: int
    balloon_position: ClassVar[slice] = slice(0, 3)  # r_B [m]
    balloon_attitude: ClassVar[slice] = slice(3, 6)  # Theta_B [rad]
    swing: ClassVar[slice] = slice(6, 8)  # Theta_P [rad]
    balloon_velocity: ClassVar[slice] = slice(8, 11)  # dr_B [m/s]
    balloon_rates: ClassVar[slice] = slice(11, 14)  # dTheta_B [rad/s]
    swing_rates: ClassVar[slice] = slice(14, 16)  # dTheta_P [rad/s]
    coordinates: ClassVar[slice] = slice(0, 8)  # q = [r_B, Theta_B, Theta_P]
    velocities: ClassVar[slice] = slice(8, 16)  # dq (their rows of dx/dt are the accelerations ddq)
    balloon_payload: ClassVar[slice] = slice(0, 16)  # x_BP

    @property
    def size(self) -> int:
        """Length of x."""
        return self.balloon_payload.stop + len(UGV_STATE_FIELDS) * self.n_ugv

    @property
    def inputs(self) -> int:
        """Length of u: a tension per tether, then UGV_INPUT_FIELDS per robot."""
        return self.n_ugv + len(UGV_INPUT_FIELDS) * self.n_ugv

    def ugv(self, i: int) -> slice:
        """Robot i's block of x (0-based)."""
        start = self.balloon_payload.stop + len(UGV_STATE_FIELDS) * i
        return slice(start, start + len(UGV_STATE_FIELDS))

    def ugv_index(self, i: int, field: str) -> int:
        """The index in x of one field of robot i."""
        return self.ugv(i).start + UGV_STATE_FIELDS.index(field)

    def tension(self, i: int) -> int:
        """The index in u of tether i's tension."""
        return i

    def accelerations(self, i: int) -> slice:
        """Robot i's block of u (ax, ay, alpha)."""
        start = self.n_ugv + len(UGV_INPUT_FIELDS) * i
        return slice(start, start + len(UGV_INPUT_FIELDS))

    def assemble(self, balloon_position, balloon_attitude, swing, balloon_velocity, balloon_rates, swing_rates,
                 ugv) -> np.ndarray:
        """x from its named parts; ``ugv``: one row of UGV_STATE_FIELDS per robot."""
        x = np.empty(self.size)
        for part, value in ((self.balloon_position, balloon_position), (self.balloon_attitude, balloon_attitude),
                            (self.swing, swing), (self.balloon_velocity, balloon_velocity),
                            (self.balloon_rates, balloon_rates), (self.swing_rates, swing_rates)):
            x[part] = value
        for i, row in enumerate(np.asarray(ugv, dtype=float).reshape(self.n_ugv, len(UGV_STATE_FIELDS))):
            x[self.ugv(i)] = row
        return x


def pendulum_direction(phi: ca.SX, theta: ca.SX) -> ca.SX:
    """e_P(phi_P, theta_P): unit vector from the payload anchor to the payload."""
    return ca.vertcat(-ca.sin(theta), ca.sin(phi) * ca.cos(theta), -ca.cos(phi) * ca.cos(theta))


class PredictionModel:
    """Continuous and discrete dynamics, outputs and tether constraints, as casadi Functions.

    Attributes:
        n_x, n_u, n_ugv, n_d: sizes. ode(x, u, wind) -> dx/dt. step(x, u, wind) -> x after ``sample_time``
        (RK4 with ``substeps`` sub-steps, u held). output(x) -> y. tether_lengths_sq(x) -> K.
        ode_disturbed, linearised_disturbed (also -> d(dx/dt)/dd), step_disturbed: the same with d.
        shoot_disturbed(x, u, wind, d, dt) -> x after dt [s] (RK4, ``substeps`` sub-steps, whatever dt).
        Given ``parameters`` (the symbols of ``params``' symbolic fields, cosim.mpc.parametric), every
        Function takes them as its last input p: compiled once, it serves any parameter values.
    """

    def __init__(self, params: PlantParams, ugv: UgvParams, sample_time: float = 1.0, substeps: int = 10,
                 parameters: ca.SX | None = None):
        self.params = params
        self.parameters = parameters
        extra = [] if parameters is None else [parameters]  # the symbols of params' symbolic fields: a last input p
        self.n_ugv = params.tethers.count
        self.layout = StateLayout(self.n_ugv)
        self.n_x = self.layout.size
        self.n_u = self.layout.inputs
        self.sample_time = sample_time
        self.n_d = len(DISTURBANCE_FIELDS)
        x = ca.SX.sym("x", self.n_x)
        u = ca.SX.sym("u", self.n_u)
        wind = ca.SX.sym("wind", 3)
        d = ca.SX.sym("d", self.n_d)
        xdot, y, k, a_x, a_u = self._expressions(x, u, wind, d)
        a_d = ca.jacobian(xdot, d)
        names = ["x", "u", "wind", "d"]
        p_name = ["p"] if extra else []
        self.ode_disturbed = ca.Function("mpc_ode_d", [x, u, wind, d, *extra], [xdot], names + p_name, ["xdot"])
        self.linearised_disturbed = ca.Function("mpc_linearised_d", [x, u, wind, d, *extra], [xdot, a_x, a_u, a_d],
                                                names + p_name, ["xdot", "A", "B", "B_d"])
        self.step_disturbed = ca.Function("mpc_step_d", [x, u, wind, d, *extra],
                                          [self._rk4(x, u, wind, d, sample_time, substeps, extra)], names + p_name,
                                          ["x_next"])
        dt = ca.SX.sym("dt")
        self.shoot_disturbed = ca.Function("mpc_shoot_d", [x, u, wind, d, dt, *extra],
                                           [self._rk4(x, u, wind, d, dt, substeps, extra)], [*names, "dt", *p_name],
                                           ["x_next"])
        zero = ca.DM.zeros(self.n_d)
        self.ode = ca.Function("mpc_ode", [x, u, wind, *extra], [self.ode_disturbed(x, u, wind, zero, *extra)],
                               names[:3] + p_name, ["xdot"])
        self.linearised = ca.Function("mpc_linearised", [x, u, wind, *extra],
                                      self.linearised_disturbed(x, u, wind, zero, *extra)[:3], names[:3] + p_name,
                                      ["xdot", "A", "B"])
        self.step = ca.Function("mpc_step", [x, u, wind, *extra], [self.step_disturbed(x, u, wind, zero, *extra)],
                                names[:3] + p_name, ["x_next"])
        self.output = ca.Function("mpc_output", [x, *extra], [y], ["x", *p_name], ["y"])
        self.tether_lengths_sq = ca.Function("mpc_tether_K", [x, *extra], [k], ["x", *p_name], ["K"])

    def bound(self, params: PlantParams) -> PredictionModel:
        """This parametric model (built with ``parameters``) with p fixed at ``params``' values: the same attributes,
        every Function without the input p (a thin wrapper, nothing rebuilt)."""
        if self.parameters is None:
            raise ValueError("PredictionModel.bound: the model has no parameter input p")
        values = ca.DM(parameter_vector(params))
        copy = object.__new__(PredictionModel)
        copy.__dict__.update(self.__dict__)
        copy.params, copy.parameters = params, None
        for name in MODEL_FUNCTIONS:
            setattr(copy, name, _with_last_input(getattr(self, name), values))
        return copy

    # -- layout ----------------------------------------------------------------------------
    def accel_slice(self, i: int) -> slice:
        """Robot i's accelerations in u."""
        return self.layout.accelerations(i)

    # -- equations -------------------------------------------------------------------------
    def _expressions(self, x: ca.SX, u: ca.SX, wind: ca.SX, d: ca.SX) -> tuple[ca.SX, ...]:
        """(dx/dt, y, K, d(dx/dt)/dx, d(dx/dt)/du)."""
        p, at = self.params, self.layout
        q, dq = x[at.coordinates], x[at.velocities]
        points = bodies.balloon_points(p, x[at.balloon_position], x[at.balloon_attitude])
        r_p = points["payload_anchor"] + p.payload.tether_length * pendulum_direction(*ca.vertsplit(x[at.swing]))
        v_p = ca.jtimes(r_p, q, dq)
        omega_b = bodies.body_rates(x[at.balloon_attitude], x[at.balloon_rates])
        kinetic = bodies.kinetic_energy(p, x[at.balloon_velocity], omega_b, v_p)

        generalized = generalized_force(points["r_B"], bodies.balloon_load(p, x[at.balloon_velocity], wind), q)
        torque = euler_rate_matrix(x[at.balloon_attitude]).T @ (bodies.balloon_torque(p, omega_b) + d[3:6])
        generalized += ca.vertcat(ca.DM.zeros(3), torque, ca.DM.zeros(2))
        generalized += generalized_force(r_p, bodies.payload_load(p, v_p, wind), q)
        generalized += generalized_force(points["r_B"], d[0:3], q) + generalized_force(r_p, d[6:9], q)
        k = []
        for i, anchor in enumerate(points["anchors"]):
            d = ca.vertcat(x[at.ugv_index(i, "x")], x[at.ugv_index(i, "y")], 0) - anchor
            generalized += generalized_force(anchor, u[at.tension(i)] * d / ca.norm_2(d), q)
            k.append(ca.dot(d, d))
        mass_matrix, rhs = lagrange_equations(kinetic, q, dq, generalized)
        ddq = ca.solve(mass_matrix, rhs)

        ugv_rates = []
        for i in range(self.n_ugv):
            rates = [x[at.ugv_index(i, f)] for f in ("vx", "vy", "omega")]
            ugv_rates.append(ca.vertcat(*rates, u[at.accelerations(i)]))
        accel = ca.SX.sym("ddq", ddq.shape[0])  # ddq as a free symbol, for the Jacobians
        xdot_of_accel = ca.vertcat(dq, accel, *ugv_rates)
        a_x, a_u = _implicit_jacobians(xdot_of_accel, accel, mass_matrix @ accel - rhs, x, u)
        a_x, a_u = ca.substitute([a_x, a_u], [accel], [ddq])
        xdot = ca.vertcat(dq, ddq, *ugv_rates)
        y = ca.vertcat(r_p, x[at.swing_rates])
        return xdot, y, ca.vertcat(*k), a_x, a_u

    def _rk4(self, x: ca.SX, u: ca.SX, wind: ca.SX, d: ca.SX, duration: float | ca.SX, substeps: int,
             extra: list[ca.SX]) -> ca.SX:
        h = duration / substeps
        for _ in range(substeps):
            x = self.rk4_step(x, u, wind, d, h, extra)
        return x

    def rk4_step(self, x: ca.SX, u: ca.SX, wind: ca.SX, d: ca.SX, h: float | ca.SX, extra: list[ca.SX]) -> ca.SX:
        """One classical Runge-Kutta step of h [s] of dx/dt = f(x, u, wind, d) (``extra``: [p] or [])."""
        ode = self.ode_disturbed
        k1 = ode(x, u, wind, d, *extra)
        k2 = ode(x + 0.5 * h * k1, u, wind, d, *extra)
        k3 = ode(x + 0.5 * h * k2, u, wind, d, *extra)
        k4 = ode(x + h * k3, u, wind, d, *extra)
        return x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)


#: The Functions of a PredictionModel (each takes p last when the model is parametric).
MODEL_FUNCTIONS = ("ode_disturbed", "linearised_disturbed", "step_disturbed", "shoot_disturbed", "ode", "linearised",
                   "step", "output", "tether_lengths_sq")


def _with_last_input(function: ca.Function, value: ca.DM) -> ca.Function:
    """``function`` with its last input fixed at ``value``, under the same name and input and output names."""
    inputs = [ca.MX.sym(function.name_in(i), function.sparsity_in(i)) for i in range(function.n_in() - 1)]
    return ca.Function(function.name(), inputs, function.call([*inputs, value]), function.name_in()[:-1],
                       function.name_out())


def _implicit_jacobians(f: ca.SX, accel: ca.SX, residual: ca.SX, x: ca.SX, u: ca.SX) -> tuple[ca.SX, ca.SX]:
    """df/dx, df/du of f(x, u, a(x, u)) where a solves residual(x, u, a) = M(x) a - b(x, u) = 0.

    Implicit function theorem: da/dx = -M^-1 dr/dx (a held), so df/dx = f_x + f_a da/dx;
    one solve of M with the partial derivatives instead of differentiating the solve itself
    (about a third of the operations).
    """
    mass_matrix = ca.jacobian(residual, accel)
    f_a = ca.jacobian(f, accel)
    da_dx = -ca.solve(mass_matrix, ca.jacobian(residual, x))
    da_du = -ca.solve(mass_matrix, ca.jacobian(residual, u))
    return ca.jacobian(f, x) + f_a @ da_dx, ca.jacobian(f, u) + f_a @ da_du
