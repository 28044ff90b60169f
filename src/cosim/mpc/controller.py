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

Both solvers build the same QP (cosim.mpc.qp, condensed to the inputs) from a
linearisation of the model about a nominal trajectory, discretised exactly
(zero-order hold, batched matrix exponential, cosim.mpc.discretise), and solve it
with DAQP (dual active set; ``qp_solver = "osqp"`` for ADMM):

- ``ltv``: one QP per sample, the model linearised along the shifted previous
  prediction: the paper's linear time-varying MPC;
- ``nmpc``: the nonlinear program by multiple shooting, solved by sequential
  quadratic programming (Gauss-Newton Hessian): each iteration uses the
  nonlinear RK4 shooting of every interval with the exact-discretisation
  sensitivities, until the shooting gaps are below ``defect_tolerance`` (then the
  nonlinear dynamics hold) or ``max_iterations`` is reached; warm-started from the
  shifted previous solution, whose gaps are already small (real-time iteration
  in the limit ``max_iterations = 1``).

The model functions are compiled to C once per machine (cosim.mpc.codegen,
``code_generation``); without a compiler they run in CasADi's virtual machine.

A failed solve never yields NaN: the shifted previous plan is used (status 1),
or, without one, the UGVs are braked to rest within a_max (status 2).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Literal

import casadi as ca
import numpy as np
from threadpoolctl import ThreadpoolController

from ..parameters import PlantParams, UgvParams, _problems_positive, _raise_if, quantity
from .codegen import CompileReport, DenseCall, compiled, densified
from .discretise import balancing, zoh_batch
from .prediction import N_BP, PredictionModel
from .qp import QP_SOLVERS, CondensedQp, condense, difference_operator, solve_qp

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
    max_iterations: int = quantity(3, "1", "SQP iteration limit per sample (nmpc); 1 is a real-time iteration")
    defect_tolerance: float = quantity(1e-6, "1", "largest shooting gap of a converged nmpc solution")
    qp_solver: str = quantity("daqp", "", "QP solver: daqp (dual active set) or osqp (ADMM)")
    code_generation: bool = quantity(True, "", "compile the model functions to C (cached; needs a C compiler)")
    blas_threads: int = quantity(1, "1", "BLAS threads during a solve (its matrices are small: one thread is fastest)")

    def __post_init__(self) -> None:
        problems = []
        if self.solver not in SOLVERS:
            problems.append(f"MpcSettings.solver = {self.solver!r}: allowed: {', '.join(SOLVERS)}")
        if self.qp_solver not in QP_SOLVERS:
            problems.append(f"MpcSettings.qp_solver = {self.qp_solver!r}: allowed: {', '.join(QP_SOLVERS)}")
        for name in ("horizon", "substeps", "max_iterations", "blas_threads"):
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
        self.kept = self._kept_states()
        self.n_x = len(self.kept)
        self._functions = self._compile()
        self.qp_constants = _QpConstants.of(self)
        self.state_scale: np.ndarray | None = None  # balancing of the discretisation (cosim.mpc.discretise)
        self._blas = ThreadpoolController()  # small matrices: one BLAS thread is several times faster than two
        self._plan_u: np.ndarray | None = None  # (N, n_u)
        self._plan_x: np.ndarray | None = None  # (N, n_x): x_1..x_N of the optimised states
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

    def _kept_states(self) -> np.ndarray:
        """Indices of the states optimised: all but each UGV's heading and yaw rate.

        With the yaw acceleration held at zero (as in the paper's experiments) theta_i
        and omega_i evolve on their own and act on nothing else (the tether anchor is
        the UGV's position), so leaving them out changes no prediction.
        """
        ugv = [self.model.ugv_slice(i).start + j for i in range(self.n) for j in (0, 1, 3, 4)]
        return np.r_[np.arange(N_BP), ugv]

    def reduce(self, x: np.ndarray) -> np.ndarray:
        """The optimised states of a full 34-state vector."""
        return np.asarray(x, dtype=float)[..., self.kept]

    def expand(self, x: np.ndarray) -> np.ndarray:
        """A full state vector (heading and yaw rate zero) from optimised states (..., n_x)."""
        full = np.zeros(np.shape(x)[:-1] + (self.model.n_x,))
        full[..., self.kept] = x
        return full

    def _compile(self) -> dict[str, DenseCall]:
        """linear: (x, u, wind) -> f, df/dx, df/du, y, dy/dx, K, dK/dx; step: the RK4 shooting; both mapped."""
        m, N = self.model, self.settings.horizon
        x, u, wind = ca.SX.sym("x", self.n_x), ca.SX.sym("u", self.n_u), ca.SX.sym("wind", 3)
        u_model = ca.DM(self._select) @ u
        full = ca.SX.zeros(m.n_x)
        full[self.kept.tolist()] = x
        f = m.ode(full, u_model, wind)[self.kept.tolist()]
        y, k = m.output(full), m.tether_lengths_sq(full)
        linear = ca.Function("mpc_linear", [x, u, wind], [f, ca.jacobian(f, x), ca.jacobian(f, u),
                                                         y, ca.jacobian(y, x), k, ca.jacobian(k, x)])
        step = ca.Function("mpc_shoot", [x, u, wind], [m.step(full, u_model, wind)[self.kept.tolist()]]).expand()
        linear, step = densified(linear), densified(step)
        self.compile_reports: list[CompileReport] = []
        if self.settings.code_generation:
            (linear, linear_report), (step, step_report) = compiled(linear), compiled(step)
            self.compile_reports = [linear_report, step_report]
        outputs = densified(ca.Function("mpc_outputs", [x], [y]))
        return {"linear": DenseCall(linear.map(N + 1)), "step": DenseCall(step.map(N)),
                "rollout": DenseCall(step.mapaccum(N)), "outputs": DenseCall(outputs.map(N))}

    def rollout(self, x0: np.ndarray, inputs: np.ndarray, wind: np.ndarray) -> np.ndarray:
        """x_1..x_N of the nonlinear prediction from x0 under inputs (N, n_u)."""
        return self._functions["rollout"](x0, np.asarray(inputs).T, wind)[0].T

    def shoot(self, x0: np.ndarray, states: np.ndarray, inputs: np.ndarray, wind: np.ndarray) -> np.ndarray:
        """F(x_k, u_k) for k = 0..N-1 with x_0 = x0 and x_1.. = states[:-1]: every interval at once."""
        starts = np.vstack([x0, states[:-1]])
        return self._functions["step"](starts.T, inputs.T, wind)[0].T

    # -- one sample ------------------------------------------------------------------------
    def solve(self, x0: np.ndarray, references: np.ndarray, wind: np.ndarray | None = None) -> MpcResult:
        """Accelerations for the next sample from state x0 and previewed references (N x 3) [m]."""
        with self._blas.limit(limits=self.settings.blas_threads, user_api="blas"):
            return self._solve(x0, references, wind)

    def _solve(self, x0: np.ndarray, references: np.ndarray, wind: np.ndarray | None) -> MpcResult:
        started = time.perf_counter()
        s = self.settings
        wind = np.zeros(3) if wind is None else np.asarray(wind, dtype=float)
        x0 = np.asarray(x0, dtype=float)
        if not np.all(np.isfinite(x0)):
            bad = [k for k in range(len(x0)) if not np.isfinite(x0[k])]
            return self._finish(self._fallback(x0, f"state entries {bad} are not finite", 0), started)
        refs = np.zeros((s.horizon, 5))
        refs[:, 0:3] = np.asarray(references, dtype=float)
        t_prev = self.previous_tensions if self.previous_tensions is not None else self._static_tensions(x0)
        z0 = self.reduce(x0)
        stage = _QpStage(self, z0, refs, t_prev, wind)
        u_nom, x_nom = self._nominal(z0, t_prev, wind)
        nonlinear = s.solver == "nmpc"
        shooting = self.shoot(z0, x_nom, u_nom, wind) if nonlinear else None
        iterations, message, ok = 0, "", False
        try:
            for iterations in range(1, (s.max_iterations if nonlinear else 1) + 1):
                u_new, x_new, message = stage.solve(u_nom, x_nom, shooting)
                if u_new is None:
                    ok = False
                    break
                u_nom, x_nom, ok = u_new, x_new, True
                if not nonlinear:
                    break
                shooting = self.shoot(z0, x_nom, u_nom, wind)
                gap = float(np.abs(shooting - x_nom).max())
                message = f"{'converged' if gap < s.defect_tolerance else 'stopped'}: gap {gap:.1e} after {iterations} SQP iterations"
                if gap < s.defect_tolerance:
                    break
        except (ValueError, np.linalg.LinAlgError) as error:
            ok, message = False, f"{type(error).__name__}: {error}"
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

    def _static_tensions(self, x0: np.ndarray) -> np.ndarray:
        """Tensions that hold the balloon and payload still in state x0 [N] (first guess, first sample).

        The accelerations are affine in the tensions, ddq = f0 + B_T T: T is their least-squares
        zero, clipped to at least ``min_tension``.
        """
        zero_inputs = np.zeros(self.model.n_u)
        accelerations = slice(8, N_BP)  # ddq of the balloon and payload states
        f0 = np.asarray(self.model.ode(x0, zero_inputs, np.zeros(3))).ravel()[accelerations]
        columns = []
        for i in range(self.n):
            unit = zero_inputs.copy()
            unit[i] = 1.0
            columns.append(np.asarray(self.model.ode(x0, unit, np.zeros(3))).ravel()[accelerations] - f0)
        tensions, *_ = np.linalg.lstsq(np.column_stack(columns), -f0, rcond=None)
        return np.maximum(tensions, self.settings.min_tension)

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
        outputs = self._functions["outputs"](self._plan_x.T)[0].T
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




class _QpStage:
    """The QP of one sample about a nominal trajectory (cosim.mpc.qp), solved.

    The model is linearised at (x_k^nom, u_k^nom), k = 0..N-1 (x_0^nom = x0) and
    discretised exactly: x_{k+1} = A_k x_k + B_k u_k + d_k, with d_k the exact affine
    term (ltv) or, with the nonlinear shooting F_k = F(x_k^nom, u_k^nom) given (nmpc),
    d_k = F_k - A_k x_k^nom - B_k u_k^nom, so that the QP's dynamics are exact at the
    nominal point. Outputs and tether lengths are linearised at x_{k+1}^nom.
    """

    def __init__(self, controller: MpcController, x0, refs, t_prev, wind):
        c = controller
        self.c, self.x0, self.refs, self.wind = c, x0, refs, wind
        self.lengths_sq: np.ndarray | None = None  # K at x0 (at least L^2), from the first linearisation
        self.N, self.nu, self.nx, self.k = c.settings.horizon, c.n_u, c.n_x, c.qp_constants
        previous = np.r_[t_prev, c.committed]  # u_{-1}: the input change of u_0 is taken from it
        self.change_gradient = -self.k.difference[:self.nu].T @ (self.k.input_weights[:self.nu] * previous)
        self.bounds = self.k.lower.copy(), self.k.upper.copy()
        self.bounds[0][c.n:self.nu] = self.bounds[1][c.n:self.nu] = c.committed  # u_0's accelerations are committed

    def _stage_models(self, u_nom, x_nom, shooting):
        N, nx = self.N, self.nx
        starts = np.vstack([self.x0, x_nom[:-1]])
        points = np.vstack([self.x0, x_nom])  # x_0, x_1^nom..x_N^nom: one evaluation for all
        inputs = np.vstack([u_nom, u_nom[-1:]])
        f, fx, fu, y, yx, k, kx = self.c._functions["linear"](points.T, inputs.T, self.wind)
        a_c = fx.reshape(nx, N + 1, nx).transpose(1, 0, 2)
        b_c = fu.reshape(nx, N + 1, self.nu).transpose(1, 0, 2)
        affine = f.T - _apply(a_c, points) - _apply(b_c, inputs)
        if self.c.state_scale is None:  # the balancing of the first linearisation serves every later one
            self.c.state_scale = balancing(np.abs(a_c).max(axis=0) * self.c.settings.sample_time)
        a_d, b_d, d = zoh_batch(a_c[:N], b_c[:N], affine[:N], self.c.settings.sample_time, self.c.state_scale)
        if shooting is not None:
            d = shooting - _apply(a_d, starts) - _apply(b_d, u_nom)
        if self.lengths_sq is None:
            self.lengths_sq = np.maximum(k[:, 0], self.c.plant.tethers.length**2)
        outputs = (y[:, 1:].T, yx.reshape(-1, N + 1, nx).transpose(1, 0, 2)[1:],
                   k[:, 1:].T, kx.reshape(-1, N + 1, nx).transpose(1, 0, 2)[1:])
        return a_d, b_d, d, outputs

    def build(self, u_nom, x_nom, shooting) -> tuple[CondensedQp, np.ndarray, np.ndarray]:
        """The condensed QP, and G, c of the state prediction X_k = G_k U + c_k."""
        s = self.c.settings
        a_d, b_d, d, (y, yx, k, kx) = self._stage_models(u_nom, x_nom, shooting)
        gamma, offset = condense(a_d, b_d, d, self.x0)
        weighted = self.k.output_weights[None, :, None] * yx
        out_rows = (weighted @ gamma).reshape(-1, gamma.shape[2])
        error = self.refs - y + _apply(yx, x_nom - offset)
        out_rhs = (self.k.output_weights * error).ravel()
        hessian = 2.0 * (out_rows.T @ out_rows + self.k.change_hessian)
        gradient = 2.0 * (-out_rows.T @ out_rhs + self.change_gradient)
        scale = np.abs(hessian).max()  # the minimiser does not change; the solver sees a better-scaled matrix
        hessian = 0.5 * (hessian + hessian.T) / scale + 1e-9 * np.eye(len(gradient))
        taut_rows = (kx @ gamma).reshape(-1, gamma.shape[2])
        taut = (self.lengths_sq - k + _apply(kx, x_nom - offset)).ravel()
        speed_rows = gamma[:, self.k.speed_index].reshape(-1, gamma.shape[2])
        speed_offset = offset[:, self.k.speed_index].ravel()
        lower_u, upper_u = self.bounds
        qp = CondensedQp(hessian, gradient / scale, np.vstack([taut_rows, speed_rows]),
                         np.concatenate([lower_u, taut, -s.max_speed - speed_offset]),
                         np.concatenate([upper_u, taut, s.max_speed - speed_offset]))
        return qp, gamma, offset

    def solve(self, u_nom, x_nom, shooting):
        """(U (N, nu), X (N, nx), message), or (None, None, message) when the QP has no solution.

        The speed bounds are added lazily: the QP is solved with the tether
        equalities, the input bounds and the speed rows of the stages where the
        nominal speed is above half the bound; if that solution breaks another
        speed bound, again with every row. A solution that keeps every bound is
        the optimum of the whole QP.
        """
        qp, gamma, offset = self.build(u_nom, x_nom, shooting)
        solver, n_taut = self.c.settings.qp_solver, self.N * self.c.n
        near = np.abs(x_nom[:, self.k.speed_index]).ravel() > 0.5 * self.c.settings.max_speed
        u, message = solve_qp(qp.with_rows(np.r_[np.arange(n_taut), n_taut + np.flatnonzero(near)]), solver,
                              warm_start=u_nom.ravel())
        if u is not None and np.any(qp.row_violation(u) > 1e-9):
            u, message = solve_qp(qp, solver, warm_start=u)
            message += " (all speed bounds)"
        if u is None:
            return None, None, message
        x = gamma @ u + offset
        return u.reshape(self.N, self.nu), x, message


@dataclass(frozen=True)
class _QpConstants:
    """The parts of the QP that do not change from sample to sample."""

    output_weights: np.ndarray  # W_y, diagonal (5)
    input_weights: np.ndarray  # W_u, diagonal (N nu)
    difference: np.ndarray  # W_u D (N nu x N nu): weighted input changes
    change_hessian: np.ndarray  # D' W_u^2 D
    speed_index: list[int]  # vx, vy of every UGV in the optimised states
    lower: np.ndarray  # input bounds before the committed accelerations are fixed
    upper: np.ndarray

    @classmethod
    def of(cls, c: MpcController) -> _QpConstants:
        s, n, N = c.settings, c.n, c.settings.horizon
        output_weights = np.r_[[s.weight_position / s.position_scale] * 3, [s.weight_swing_rate / s.swing_rate_scale] * 2]
        input_weights = np.tile(np.r_[[s.weight_tension_change / s.tension_scale] * n,
                                      [s.weight_accel_change / s.accel_scale] * 2 * n], N)
        difference = input_weights[:, None] * difference_operator(N, c.n_u)
        lower = np.tile(np.r_[np.full(n, s.min_tension), np.full(2 * n, -c.ugv.a_max)], N)
        upper = np.tile(np.r_[np.full(n, np.inf), np.full(2 * n, c.ugv.a_max)], N)
        return cls(output_weights, input_weights, difference, difference.T @ difference,
                   [N_BP + 4 * i + j for i in range(n) for j in (2, 3)], lower, upper)


def _apply(matrices: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """M_k v_k for stacks M (K, r, c) and v (K, c)."""
    return (matrices @ vectors[:, :, None])[:, :, 0]
