"""The paper's optimal control problem (eq. 8 and the Lagrange term eq. 9), two ways:

    min  sum_k |C_y W_y (r_k - y(x_k))|^2 + |C_u W_du (u_k - u_{k-1})|^2
    s.t. x_{k+1} = F(x_k, u_k)      (prediction model, cosim.mpc.prediction)
         K_i(x_k) = L_i^2           (taut tethers, eq. 7; L_i the measured tether length)
         u_v >= T_min, |u_R| <= a_max, |v_UGV| <= v_max

over N samples of T_s (paper: 1 s, N = 15), the reference previewed over the
horizon; u = [u_v (tensions), ax, ay of each UGV] (yaw acceleration held at zero).
The command sent at time t applies from t + T_s on (the master publishes a 1 s
controller's output when its step ends), so the first acceleration of the
horizon is the one already committed and the optimisation decides the next:
the computation delay is part of the model.

Both solvers build the same QP (``_QpBuilder``, condensed to the inputs) from a
linearisation of the model about a nominal trajectory and solve it with OSQP:

- ``ltv``: one QP per sample; the continuous model is linearised along the
  shifted previous prediction and discretised exactly (zero-order hold, matrix
  exponential): the paper's linear time-varying MPC;
- ``nmpc``: the nonlinear program by multiple shooting, solved by sequential
  quadratic programming (Gauss-Newton Hessian): each iteration uses the
  nonlinear RK4 shooting defects with the exact-discretisation sensitivities,
  until the defects vanish (then the nonlinear dynamics hold exactly); warm-
  started from the shifted previous solution.

A failed solve never yields NaN: the shifted previous plan is used (status 1),
or, without one, the UGVs are braked to rest within a_max (status 2).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Literal

import casadi as ca
import numpy as np
import osqp
import scipy.linalg
import scipy.sparse as sp

from ..parameters import PlantParams, UgvParams, _problems_positive, _raise_if, quantity
from .prediction import PredictionModel

SolverKind = Literal["nmpc", "ltv"]
SOLVERS = ("nmpc", "ltv")
STATUS_OK, STATUS_FALLBACK, STATUS_STOPPING = 0, 1, 2


@dataclass(frozen=True)
class MpcSettings:
    """Horizon, weights, scales and bounds of the controller."""

    solver: SolverKind = "ltv"
    sample_time: float = quantity(1.0, "s", "control sample time T_s (paper)")
    horizon: int = quantity(15, "1", "prediction and control horizon N, in samples (paper: 15 s)")
    substeps: int = quantity(5, "1", "RK4 sub-steps per sample of the nonlinear prediction")
    position_scale: float = quantity(0.1, "m", "output scale c_y of the payload position")
    swing_rate_scale: float = quantity(0.02, "rad/s", "output scale c_y of the swing rates")
    tension_scale: float = quantity(1.0, "N", "input scale c_u of the tensions")
    accel_scale: float = quantity(0.1, "m/s2", "input scale c_u of the accelerations")
    weight_position: float = quantity(1.0, "1", "w_y of the payload position")
    weight_swing_rate: float = quantity(1.0, "1", "w_y of the swing rates (the paper biases towards them)")
    weight_tension_change: float = quantity(1.0, "1", "w_du of tension changes (the paper biases towards them)")
    weight_accel_change: float = quantity(0.3, "1", "w_du of acceleration changes")
    min_tension: float = quantity(1.0, "N", "lower bound of every tether tension (keeps them taut)")
    max_speed: float = quantity(0.5, "m/s", "bound of each UGV velocity component")
    max_iterations: int = quantity(10, "1", "SQP iteration limit per sample (nmpc)")
    defect_tolerance: float = quantity(1e-6, "1", "largest shooting defect of a converged nmpc solution")

    def __post_init__(self) -> None:
        problems = []
        if self.solver not in SOLVERS:
            problems.append(f"MpcSettings.solver = {self.solver!r}: allowed: {', '.join(SOLVERS)}")
        for name in ("horizon", "substeps", "max_iterations"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                problems.append(f"MpcSettings.{name} = {value!r}: must be an integer >= 1")
        problems += _problems_positive(self, ("sample_time", "position_scale", "swing_rate_scale", "tension_scale",
                                              "accel_scale", "max_speed", "defect_tolerance"))
        problems += _problems_positive(self, ("weight_position", "weight_swing_rate", "weight_tension_change",
                                              "weight_accel_change", "min_tension"), allow_zero=True)
        _raise_if(problems)


@dataclass
class MpcResult:
    """One controller sample: the accelerations to apply next (n x 3), status, timing, prediction."""

    accelerations: np.ndarray
    status: int
    solve_time: float
    message: str = ""
    iterations: int = 0
    predicted_outputs: np.ndarray = field(default_factory=lambda: np.zeros((0, 5)))


class MpcController:
    """Receding-horizon controller for the UGVs (see the module docstring)."""

    def __init__(self, plant: PlantParams, ugv: UgvParams, settings: MpcSettings = MpcSettings()):
        self.plant, self.ugv, self.settings = plant, ugv, settings
        self.model = PredictionModel(plant, ugv, settings.sample_time, settings.substeps)
        self.n = self.model.n_ugv
        self.n_u = 3 * self.n  # tensions, then ax, ay per UGV
        self._select = self._input_selection()
        self._functions = self._compile()
        self._plan_u: np.ndarray | None = None  # (N, n_u)
        self._plan_x: np.ndarray | None = None  # (N, n_x): x_1..x_N
        self.committed = np.zeros(2 * self.n)  # accelerations applying during the current sample
        self.previous_tensions: np.ndarray | None = None

    # -- model pieces ----------------------------------------------------------------------
    def _input_selection(self) -> np.ndarray:
        """S with u_model (12) = S u (9): tensions, then (ax, ay, alpha = 0) per UGV."""
        select = np.zeros((self.model.n_u, self.n_u))
        select[0:self.n, 0:self.n] = np.eye(self.n)
        for i in range(self.n):
            select[self.model.accel_slice(i).start, self.n + 2 * i] = 1.0
            select[self.model.accel_slice(i).start + 1, self.n + 2 * i + 1] = 1.0
        return select

    def _compile(self) -> dict[str, ca.Function]:
        m, N = self.model, self.settings.horizon
        x, u, wind = ca.SX.sym("x", m.n_x), ca.SX.sym("u", self.n_u), ca.SX.sym("wind", 3)
        u_model = ca.DM(self._select) @ u
        f = m.ode(x, u_model, wind)
        y, k = m.output(x), m.tether_lengths_sq(x)
        linear = ca.Function("lin", [x, u, wind], [f, ca.jacobian(f, x), ca.jacobian(f, u),
                                                  y, ca.jacobian(y, x), k, ca.jacobian(k, x)])
        step = ca.Function("step", [x, u, wind], [m.step(x, u_model, wind)])
        return {"linear": linear.map(N + 1), "step": step.map(N), "step1": step}

    def rollout(self, x0: np.ndarray, inputs: np.ndarray, wind: np.ndarray) -> np.ndarray:
        """x_1..x_N of the nonlinear prediction from x0 under inputs (N, n_u)."""
        states, x = [], x0
        for u in inputs:
            x = np.asarray(self._functions["step1"](x, u, wind)).ravel()
            states.append(x)
        return np.array(states)

    # -- one sample ------------------------------------------------------------------------
    def solve(self, x0: np.ndarray, references: np.ndarray, wind: np.ndarray | None = None) -> MpcResult:
        """Accelerations for the next sample from state x0 and previewed references (N x 3) [m]."""
        started = time.perf_counter()
        s = self.settings
        wind = np.zeros(3) if wind is None else np.asarray(wind, dtype=float)
        x0 = np.asarray(x0, dtype=float)
        refs = np.zeros((s.horizon, 5))
        refs[:, 0:3] = np.asarray(references, dtype=float)
        lengths_sq = np.maximum(np.asarray(self.model.tether_lengths_sq(x0)).ravel(), self.plant.tethers.length**2)
        t_prev = self.previous_tensions if self.previous_tensions is not None else self._static_tensions()
        u_nom, x_nom = self._nominal(x0, t_prev, wind)
        problem = _QpBuilder(self, x0, refs, lengths_sq, t_prev, wind)
        iterations, message, ok = 0, "", False
        if not np.all(np.isfinite(x0)):
            bad = [k for k in range(len(x0)) if not np.isfinite(x0[k])]
            return self._finish(self._fallback(x0, f"state entries {bad} are not finite", 0), started)
        try:
            for iterations in range(1, (s.max_iterations if s.solver == "nmpc" else 1) + 1):
                u_new, x_new, qp_status = problem.solve(u_nom, x_nom, nonlinear=(s.solver == "nmpc"))
                if u_new is None:
                    message = f"QP: {qp_status}"
                    break
                u_nom, x_nom = u_new, x_new
                if s.solver == "ltv":
                    ok, message = True, qp_status
                    break
                defect = np.abs(self.rollout(x0, u_nom, wind) - x_nom).max()
                if defect < s.defect_tolerance:
                    ok, message = True, f"converged: defect {defect:.1e}"
                    break
                message = f"not converged after {iterations} iterations: defect {defect:.1e}"
            else:
                ok = s.solver == "nmpc" and iterations == s.max_iterations and u_nom is not None
        except (ValueError, np.linalg.LinAlgError, osqp.OSQPException) as error:
            message = f"{type(error).__name__}: {error}"
        if ok and np.all(np.isfinite(u_nom)) and np.all(np.isfinite(x_nom)):
            self._plan_u, self._plan_x = u_nom, x_nom
            self.previous_tensions = u_nom[0, 0:self.n].copy()
            result = self._result(STATUS_OK, message, iterations)
        else:
            result = self._fallback(x0, message, iterations)
        return self._finish(result, started)

    def _finish(self, result: MpcResult, started: float) -> MpcResult:
        self.committed = result.accelerations[:, 0:2].ravel().copy()
        result.solve_time = time.perf_counter() - started
        return result

    def _static_tensions(self) -> np.ndarray:
        """A first guess of the tensions: net lift shared by the tethers at ~45 deg [N]."""
        b, env, pl = self.plant.balloon, self.plant.environment, self.plant.payload
        lift = (env.rho_air - env.rho_gas) * b.volume * env.g - b.mass * env.g - pl.mass * env.g
        return np.full(self.n, max(lift / self.n / 0.7, self.settings.min_tension))

    def _nominal(self, x0: np.ndarray, t_prev: np.ndarray, wind: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Shifted previous plan (inputs and prediction), or holding the committed command."""
        N = self.settings.horizon
        if self._plan_u is not None:
            u = np.vstack([self._plan_u[1:], self._plan_u[-1:]])
            x = np.vstack([self._plan_x[1:], self._plan_x[-1:]])
        else:
            u = np.tile(np.concatenate([t_prev, np.zeros(2 * self.n)]), (N, 1))
            x = None
        u[0, self.n:] = self.committed
        if x is None or self.settings.solver == "nmpc":
            x = self.rollout(x0, u, wind)
        return u, x

    def _result(self, status: int, message: str, iterations: int) -> MpcResult:
        next_accel = self._plan_u[1, self.n:] if self.settings.horizon > 1 else np.zeros(2 * self.n)
        accelerations = np.column_stack([next_accel.reshape(self.n, 2), np.zeros(self.n)])
        outputs = np.asarray(self.model.output.map(len(self._plan_x))(self._plan_x.T)).T
        return MpcResult(accelerations, status, 0.0, message, iterations, outputs)

    def _fallback(self, x0: np.ndarray, message: str, iterations: int) -> MpcResult:
        if self._plan_u is not None:
            self._plan_u = np.vstack([self._plan_u[1:], self._plan_u[-1:]])
            self._plan_x = np.vstack([self._plan_x[1:], self._plan_x[-1:]])
            result = self._result(STATUS_FALLBACK, f"solve failed ({message}): shifted previous plan", iterations)
            return result
        velocities = np.nan_to_num(np.array([x0[self.model.ugv_slice(i)][3:5] for i in range(self.n)]))
        brake = np.clip(-velocities / self.settings.sample_time, -self.ugv.a_max, self.ugv.a_max)
        return MpcResult(np.column_stack([brake, np.zeros(self.n)]), STATUS_STOPPING, 0.0,
                         f"solve failed ({message}): braking to rest", iterations)


class _QpBuilder:
    """The QP of one sample, condensed to the inputs U = [u_0, ..., u_{N-1}].

    The model linearised at (x_k^nom, u_k^nom) and discretised exactly (zero-order
    hold) gives x_{k+1} = A_k x_k + B_k u_k + d_k, with d_k its affine term (ltv) or
    F(x^nom, u^nom) - A x^nom - B u^nom (nmpc, F the nonlinear RK4 shooting). The
    states are eliminated, X = Gamma U + c, leaving a dense QP in 3n N inputs with
    the tether equalities K_x x_k = L^2 - K(x^nom) + K_x x^nom, the UGV speed bounds
    and the input bounds as rows; it is solved by OSQP.
    """

    def __init__(self, controller: MpcController, x0, refs, lengths_sq, t_prev, wind):
        self.c, self.x0, self.refs, self.lengths_sq, self.t_prev, self.wind = controller, x0, refs, lengths_sq, t_prev, wind
        self.N, self.nu, self.nx = controller.settings.horizon, controller.n_u, controller.model.n_x

    def _prediction(self, u_nom, x_nom, nonlinear):
        """Gamma (N nx x N nu), c (N nx): the stacked x_1..x_N as an affine function of U."""
        c, s = self.c, self.c.settings
        N, nu, nx = self.N, self.nu, self.nx
        starts = np.vstack([self.x0, x_nom[:-1]])
        points = np.vstack([self.x0, x_nom])  # x_0, x_1^nom, ..., x_N^nom: one evaluation for everything
        inputs = np.vstack([u_nom, u_nom[-1:]])
        f, fx, fu, y, yx, k, kx = (np.asarray(a) for a in c._functions["linear"](points.T, inputs.T, self.wind))
        self.outputs = (y[:, 1:], yx[:, nx:], k[:, 1:], kx[:, nx:])
        shooting = np.asarray(c._functions["step"](starts.T, u_nom.T, self.wind)).T if nonlinear else None
        gamma = np.zeros((N * nx, N * nu))
        offset = np.zeros(N * nx)
        previous_rows, previous_offset = None, self.x0
        for k in range(N):
            a_c, b_c = fx[:, k * nx:(k + 1) * nx], fu[:, k * nu:(k + 1) * nu]
            a_d, b_d, affine = _discretise(a_c, b_c, f[:, k] - a_c @ starts[k] - b_c @ u_nom[k], s.sample_time)
            if nonlinear:
                affine = shooting[k] - a_d @ starts[k] - b_d @ u_nom[k]
            rows = np.zeros((nx, N * nu))
            if previous_rows is not None:
                rows[:, :k * nu] = a_d @ previous_rows[:, :k * nu]
            rows[:, k * nu:(k + 1) * nu] = b_d
            offset_k = a_d @ previous_offset + affine
            gamma[k * nx:(k + 1) * nx] = rows
            offset[k * nx:(k + 1) * nx] = offset_k
            previous_rows, previous_offset = rows, offset_k
        return gamma, offset

    def solve(self, u_nom: np.ndarray, x_nom: np.ndarray, nonlinear: bool):
        c, s = self.c, self.c.settings
        N, nu, nx, n = self.N, self.nu, self.nx, c.n
        gamma, offset = self._prediction(u_nom, x_nom, nonlinear)
        y, yx, k, kx = self.outputs
        w_y = np.r_[[s.weight_position / s.position_scale] * 3, [s.weight_swing_rate / s.swing_rate_scale] * 2]
        w_u = np.r_[[s.weight_tension_change / s.tension_scale] * n, [s.weight_accel_change / s.accel_scale] * 2 * n]
        # Least-squares residuals r = M U - m: outputs, then input changes.
        out_rows, out_rhs, eq_rows, eq_rhs, speed_rows, speed_offset = [], [], [], [], [], []
        speed_index = [c.model.ugv_slice(i).start + j for i in range(n) for j in (3, 4)]
        for kk in range(N):
            g_k, c_k = gamma[kk * nx:(kk + 1) * nx], offset[kk * nx:(kk + 1) * nx]
            cx = yx[:, kk * nx:(kk + 1) * nx]
            e = self.refs[kk] - y[:, kk] + cx @ x_nom[kk]
            out_rows.append(w_y[:, None] * (cx @ g_k))
            out_rhs.append(w_y * (e - cx @ c_k))
            k_x = kx[:, kk * nx:(kk + 1) * nx]
            eq_rows.append(k_x @ g_k)
            eq_rhs.append(self.lengths_sq - k[:, kk] + k_x @ x_nom[kk] - k_x @ c_k)
            speed_rows.append(g_k[speed_index])
            speed_offset.append(c_k[speed_index])
        difference = np.eye(N * nu) - np.eye(N * nu, k=-nu)
        previous = np.zeros(N * nu)
        previous[:nu] = np.r_[self.t_prev, c.committed]
        weights = np.tile(w_u, N)
        m_matrix = np.vstack(out_rows + [weights[:, None] * difference])
        m_vector = np.concatenate(out_rhs + [weights * previous])
        p_matrix = 2 * m_matrix.T @ m_matrix
        q = -2 * m_matrix.T @ m_vector
        scale = np.abs(p_matrix).max()  # the minimiser does not change; OSQP factorises a better-conditioned matrix
        p_matrix = 0.5 * (p_matrix + p_matrix.T) / scale + 1e-9 * np.eye(N * nu)
        q = q / scale
        lb, ub = self._input_bounds()
        speed = np.vstack(speed_rows)
        speed_c = np.concatenate(speed_offset)
        a_matrix = np.vstack([np.vstack(eq_rows), speed, np.eye(N * nu)])
        lower = np.concatenate([np.concatenate(eq_rhs), -s.max_speed - speed_c, lb])
        upper = np.concatenate([np.concatenate(eq_rhs), s.max_speed - speed_c, ub])
        solver = osqp.OSQP()
        solver.setup(P=sp.triu(sp.csc_matrix(p_matrix), format="csc"), q=q, A=sp.csc_matrix(a_matrix), l=lower, u=upper,
                     verbose=False, eps_abs=1e-5, eps_rel=1e-5, max_iter=20000, polishing=True)
        solver.warm_start(x=u_nom.ravel())
        result = solver.solve(raise_error=False)
        status = str(result.info.status)
        if result.x is None or not np.all(np.isfinite(result.x)) or not status.lower().startswith("solved"):
            return None, None, status
        u = result.x.reshape(N, nu)
        x = (gamma @ result.x + offset).reshape(N, nx)
        return u, x, status

    def _input_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        c, s = self.c, self.c.settings
        n, a_max = c.n, c.ugv.a_max
        lower = np.tile(np.r_[np.full(n, s.min_tension), np.full(2 * n, -a_max)], self.N)
        upper = np.tile(np.r_[np.full(n, np.inf), np.full(2 * n, a_max)], self.N)
        lower[n:3 * n] = upper[n:3 * n] = c.committed  # the first acceleration is already committed
        return lower, upper


def _discretise(a_c: np.ndarray, b_c: np.ndarray, affine: np.ndarray, dt: float):
    """Exact zero-order-hold discretisation of dx/dt = A x + B u + c over dt."""
    nx, nu = b_c.shape
    augmented = np.zeros((nx + nu + 1, nx + nu + 1))
    augmented[:nx, :nx] = a_c
    augmented[:nx, nx:nx + nu] = b_c
    augmented[:nx, -1] = affine
    phi = scipy.linalg.expm(augmented * dt)
    return phi[:nx, :nx], phi[:nx, nx:nx + nu], phi[:nx, -1]
