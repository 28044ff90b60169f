"""The MPC's prediction model: the paper's balloon-payload system with the UGV tensions as inputs.

States (34, paper eqs. 5 and 6):

    x = [x_BP, x_R1, x_R2, x_R3]
    x_BP = [r_B (3), Theta_B (3), Theta_P (2), dr_B (3), dTheta_B (3), dTheta_P (2)]
    x_Ri = [x_i, y_i, theta_i, vx_i, vy_i, omega_i]

Inputs (12): u = [u_v, u_R], u_v = [|T_1|, |T_2|, |T_3|] [N] (the virtual inputs of the
paper), u_R = [ax_1, ay_1, alpha_1, ..., alpha_3] [m/s^2, rad/s^2].
Outputs (5): y = [r_P, dTheta_P]. Tether constraint K_i = |dr_i|^2 (eq. 7).

The payload is the paper's rigid pendulum r_P = r_B + R_ib r_BP^b + l_P e_P(Theta_P)
(eq. 3), with e_P = [-sin th, sin ph cos th, -cos ph cos th] as in the plant's
outputs; bodies, loads and the Lagrangian assembly are the plant's (cosim.bodies,
cosim.mechanics), so both models compute from the same equations.
"""

from __future__ import annotations

import casadi as ca

from .. import bodies
from ..mechanics import generalized_force, lagrange_equations
from ..parameters import PlantParams, UgvParams
from ..rotations import euler_rate_matrix

N_BP, N_UGV_STATE, N_UGV_INPUT = 16, 6, 3


def pendulum_direction(phi: ca.SX, theta: ca.SX) -> ca.SX:
    """e_P(phi_P, theta_P): unit vector from the payload anchor to the payload."""
    return ca.vertcat(-ca.sin(theta), ca.sin(phi) * ca.cos(theta), -ca.cos(phi) * ca.cos(theta))


class PredictionModel:
    """Continuous and discrete dynamics, outputs and tether constraints, as casadi Functions.

    Attributes:
        n_x, n_u, n_ugv: sizes. ode(x, u, wind) -> dx/dt. step(x, u, wind) -> x after ``sample_time``
        (RK4 with ``substeps`` sub-steps, u held). output(x) -> y. tether_lengths_sq(x) -> K.
    """

    def __init__(self, params: PlantParams, ugv: UgvParams, sample_time: float = 1.0, substeps: int = 10):
        self.params = params
        self.n_ugv = params.tethers.count
        self.n_x = N_BP + N_UGV_STATE * self.n_ugv
        self.n_u = self.n_ugv + N_UGV_INPUT * self.n_ugv
        self.sample_time = sample_time
        x = ca.SX.sym("x", self.n_x)
        u = ca.SX.sym("u", self.n_u)
        wind = ca.SX.sym("wind", 3)
        xdot, y, k, a_x, a_u = self._expressions(x, u, wind)
        self.ode = ca.Function("mpc_ode", [x, u, wind], [xdot], ["x", "u", "wind"], ["xdot"])
        self.linearised = ca.Function("mpc_linearised", [x, u, wind], [xdot, a_x, a_u],
                                      ["x", "u", "wind"], ["xdot", "A", "B"])
        self.output = ca.Function("mpc_output", [x], [y], ["x"], ["y"])
        self.tether_lengths_sq = ca.Function("mpc_tether_K", [x], [k], ["x"], ["K"])
        self.step = ca.Function("mpc_step", [x, u, wind], [self._rk4(x, u, wind, sample_time, substeps)],
                                ["x", "u", "wind"], ["x_next"])

    # -- layout ----------------------------------------------------------------------------
    def ugv_slice(self, i: int) -> slice:
        start = N_BP + N_UGV_STATE * i
        return slice(start, start + N_UGV_STATE)

    def accel_slice(self, i: int) -> slice:
        start = self.n_ugv + N_UGV_INPUT * i
        return slice(start, start + N_UGV_INPUT)

    # -- equations -------------------------------------------------------------------------
    def _expressions(self, x: ca.SX, u: ca.SX, wind: ca.SX) -> tuple[ca.SX, ...]:
        """(dx/dt, y, K, d(dx/dt)/dx, d(dx/dt)/du)."""
        p = self.params
        q = ca.vertcat(x[0:6], x[6:8])
        dq = ca.vertcat(x[8:14], x[14:16])
        points = bodies.balloon_points(p, q[0:3], q[3:6])
        r_p = points["payload_anchor"] + p.payload.tether_length * pendulum_direction(q[6], q[7])
        v_p = ca.jtimes(r_p, q, dq)
        omega_b = bodies.body_rates(q[3:6], dq[3:6])
        kinetic = bodies.kinetic_energy(p, dq[0:3], omega_b, v_p)

        generalized = generalized_force(points["r_B"], bodies.balloon_load(p, dq[0:3], wind), q)
        torque = euler_rate_matrix(q[3:6]).T @ bodies.balloon_torque(p, omega_b)
        generalized += ca.vertcat(ca.DM.zeros(3), torque, ca.DM.zeros(2))
        generalized += generalized_force(r_p, bodies.payload_load(p, v_p, wind), q)
        k = []
        for i, anchor in enumerate(points["anchors"]):
            ugv = x[self.ugv_slice(i)]
            d = ca.vertcat(ugv[0], ugv[1], 0) - anchor
            generalized += generalized_force(anchor, u[i] * d / ca.norm_2(d), q)
            k.append(ca.dot(d, d))
        mass_matrix, rhs = lagrange_equations(kinetic, q, dq, generalized)
        ddq = ca.solve(mass_matrix, rhs)

        ugv_rates = []
        for i in range(self.n_ugv):
            ugv = x[self.ugv_slice(i)]
            ugv_rates.append(ca.vertcat(ugv[3:6], u[self.accel_slice(i)]))
        accel = ca.SX.sym("ddq", ddq.shape[0])  # ddq as a free symbol, for the Jacobians
        xdot_of_accel = ca.vertcat(dq, accel, *ugv_rates)
        a_x, a_u = _implicit_jacobians(xdot_of_accel, accel, mass_matrix @ accel - rhs, x, u)
        a_x, a_u = ca.substitute([a_x, a_u], [accel], [ddq])
        xdot = ca.vertcat(dq, ddq, *ugv_rates)
        y = ca.vertcat(r_p, dq[6:8])
        return xdot, y, ca.vertcat(*k), a_x, a_u

    def _rk4(self, x: ca.SX, u: ca.SX, wind: ca.SX, duration: float, substeps: int) -> ca.SX:
        h = duration / substeps
        for _ in range(substeps):
            k1 = self.ode(x, u, wind)
            k2 = self.ode(x + 0.5 * h * k1, u, wind)
            k3 = self.ode(x + 0.5 * h * k2, u, wind)
            k4 = self.ode(x + h * k3, u, wind)
            x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        return x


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
