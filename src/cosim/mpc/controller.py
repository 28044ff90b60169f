"""The paper's optimal control problem (eq. 8 and the Lagrange term eq. 9), two ways:

    min  sum_k |C_y W_y (r_k - y(x_k))|^2 + |C_u W_du (u_k - u_{k-1})|^2 + |W_s (S x_k - s_ref)|^2
    s.t. x_{k+1} = F(x_k, u_k)      (prediction model, cosim.mpc.prediction)
         K_i(x_k) = L_i^2           (taut tethers, eq. 7; L_i the measured, effective tether length)
         u_v >= T_min, |u_R| <= a_max, |v_UGV| <= v_max, |p_UGV| <= p_max
         r_P in the payload box (soft: violated only where no plan keeps it)

over N samples of T_s (paper: 1 s, N = 15), the reference previewed over the
horizon; u = [u_v (tensions), ax, ay of each UGV] (yaw acceleration held at zero).

The last term goes beyond the paper (``FormationCost``): the payload's position fixes
three of the robots' six planar degrees of freedom, and the paper's cost leaves the
rest free, so its optimum drifts along them (the formation turned 65 deg in 120 s,
the balloon with it). It weighs each robot's sideways (tangential) offset from its
place in the formation of the first sample, relative to the formation's centroid, the
balloon's yaw and yaw rate against that first sample's yaw and zero, and the robots'
speeds. It leaves the radial spread free: that is how the robots raise and lower the
payload. All weights zero give the paper's cost.
The command computed from the measurement at time t takes effect at t + tau, the
latency (``latency``: one communication step of Mpc.fmu, whose master publishes
an output when its step ends; at most T_s). The first interval of the horizon is
[t, t + tau], under the acceleration already committed; the next N - 1 are T_s long,
and the optimisation decides their accelerations: the delay is part of the model.
With tau = T_s (Mpc.fmu communicating once per sample) every interval is T_s.

Both formulations (``MpcSettings.formulation``) build the same QP (cosim.mpc.qp, condensed to the inputs) from a
linearisation of the model about a nominal trajectory, discretised exactly
(zero-order hold, batched matrix exponential, cosim.mpc.discretise), and solve it
with DAQP (dual active set, compiled from its C sources; the QP is built and solved in C, csrc/mpc_stage.c):

- ``ltv``: one QP per sample, the model linearised along the shifted previous
  prediction: the paper's linear time-varying MPC;
- ``nmpc``: the nonlinear program by multiple shooting, solved by sequential
  quadratic programming (Gauss-Newton Hessian): each iteration uses the
  nonlinear RK4 shooting of every interval with the exact-discretisation
  sensitivities, until the shooting gaps are below ``defect_tolerance`` (then the
  nonlinear dynamics hold) or ``max_iterations`` is reached; warm-started from the
  shifted previous solution, whose gaps are already small (real-time iteration
  in the limit ``max_iterations = 1``). Full Gauss-Newton steps can cycle
  between plans: after a step that widened the largest gap, the next ones are
  damped by a proximal term mu |w - w_nom|^2 (``step_damping``; Levenberg-
  Marquardt), which leaves the fixed points unchanged.

The model functions are compiled to C once per machine (cosim.mpc.codegen,
``code_generation``); without a compiler they run in CasADi's virtual machine.

A failed solve never yields NaN: the shifted previous plan is used (status 1),
or, without one, the UGVs are braked to rest within a_max (status 2). A robot that
stops following its commands (cosim.mpc.stall: slower than half its planned speed
and by more than ``stall_speed``) is planned standing still from then on, its tether
let go slack with more than three robots (status 3).
"""

from __future__ import annotations

import time
from pathlib import Path
from dataclasses import dataclass, fields, replace
from typing import Literal

import casadi as ca
import numpy as np

from ..parameters import NON_NEGATIVE, POSITIVE, Bounds, PlantParams, UgvParams, bound_problems, quantity, raise_if_problems
from .codegen import CompileReport, DenseCall, compiled, densified
from .core import CMpcSettings, MpcCore, StateLayoutIndices
from .parametric import parameter_vector, symbolic_params
from .numerics import mpc_numerics
from ..controller_status import ControllerStatus
from .disturbance import RCOND as DISTURBANCE_RCOND
from .formation import MIN_RADIUS
from .prediction import PredictionModel
from .stall import STALL_RESPONSES, StallResponse
from .qp import QP_SOLVERS
from .stage import StageSolver, casadi_function
from ..robot_layout import ROBOT_PREFIX

Formulation = Literal["nmpc", "ltv"]
#: How the prediction is linearised: once per sample along the previous plan (ltv), or SQP iterations (nmpc).
FORMULATIONS = ("nmpc", "ltv")
#: A nominal rollout departing further than this from its start (in any state, SI units) has run away.
RUNAWAY = 1e3
#: The payload's string is slack (the payload resting on the ground) while the ground carries more than this
#: share of the model payload's weight (measured ground.normal_force).
SLACK_GROUND_SHARE = 0.5
#: A measured tether length within this fraction of the model's is the tether's effective length (beyond: the model's).
LENGTH_BAND = 0.1
#: Below this every balloon and payload rate [m/s, rad/s] counts as at rest (the first sample's trim).
REST_RATE = 1e-3
#: How much shorter than its length [m] a stopped robot's tether is held, with more than three (cosim.mpc.stall).
SLACK_MARGIN = 0.01
#: The robot states the optimisation keeps (heading and yaw rate evolve on their own: _kept_states).
KEPT_UGV_FIELDS: tuple[str, ...] = ("x", "y", "vx", "vy")


@dataclass(frozen=True)
class MpcSettings:
    """Horizon, weights, scales and bounds of the controller."""

    formulation: Formulation = "ltv"
    sample_time: float = quantity(1.0, "s", "control sample time T_s (paper)", POSITIVE)
    latency: float = quantity(1.0, "s", "time from a measurement to its command taking effect, in (0, T_s] "
                              "(Mpc.fmu: its communication step)", POSITIVE)
    horizon: int = quantity(15, "1", "prediction and control horizon N, in samples (paper: 15 s)")
    substeps: int = quantity(5, "1", "RK4 sub-steps per sample of the nonlinear prediction")
    position_scale: float = quantity(0.1, "m", "output scale c_y of the payload position", POSITIVE)
    swing_rate_scale: float = quantity(0.02, "rad/s", "output scale c_y of the swing rates", POSITIVE)
    tension_scale: float = quantity(1.0, "N", "input scale c_u of the tensions", POSITIVE)
    accel_scale: float = quantity(0.1, "m/s2", "input scale c_u of the accelerations", POSITIVE)
    weight_position: float = quantity(1.0, "1", "w_y of the payload position", NON_NEGATIVE)
    weight_swing_rate: float = quantity(1.0, "1", "w_y of the swing rates (the paper biases towards them)", NON_NEGATIVE)
    weight_tension_change: float = quantity(1.0, "1", "w_du of tension changes (the paper biases towards them)", NON_NEGATIVE)
    weight_accel_change: float = quantity(0.3, "1", "w_du of acceleration changes", NON_NEGATIVE)
    formation_scale: float = quantity(0.05, "m", "scale of a robot's sideways offset from its place in the formation",
                                      POSITIVE)
    heading_scale: float = quantity(0.05, "rad", "scale of the balloon's yaw error", POSITIVE)
    heading_rate_scale: float = quantity(0.01, "rad/s", "scale of the balloon's yaw rate", POSITIVE)
    ugv_speed_scale: float = quantity(0.1, "m/s", "scale of each robot velocity component", POSITIVE)
    weight_formation: float = quantity(1.0, "1", "weight of the robots' sideways offsets (0: the paper's cost)",
                                       NON_NEGATIVE)
    weight_heading: float = quantity(1.0, "1", "weight of the balloon's yaw and yaw rate (0: the paper's cost)",
                                     NON_NEGATIVE)
    weight_ugv_speed: float = quantity(0.1, "1", "weight of the robots' speeds (0: the paper's cost)", NON_NEGATIVE)
    disturbance_gain: float = quantity(0.3, "1", "offset-free MPC: fraction of the disturbance estimate's error "
                                       "corrected per sample (0: no estimate, the paper's MPC)", Bounds(0.0, 1.0))
    disturbance_speed: float = quantity(0.005, "m/s", "balloon speed v_d at which the disturbance estimate's gain "
                                        "is halved: gain / (1 + (|v_B| / v_d)^2)", POSITIVE)
    liftoff_speed: float = quantity(0.02, "m/s", "while the payload's string is slack, fastest rise of its reference "
                                    "(the string comes taut at about this speed)", POSITIVE)
    ground_clearance: float = quantity(0.05, "m", "the disturbance estimate is held while the payload is this "
                                       "close to the ground", NON_NEGATIVE)
    min_tension: float = quantity(1.0, "N", "lower bound of every tether tension (keeps them taut)", NON_NEGATIVE)
    stall_speed: float = quantity(0.02, "m/s", "a robot moving slower than its plan by more than this and than half "
                                  "of it at a sample is taken as stopped and planned standing still (cosim.mpc.stall; "
                                  "1e3: never)",
                                  POSITIVE)
    stall_response: StallResponse = quantity("hold", "", "once a robot is found stopped: 'hold' the payload where it "
                                             "was (a safe stop) or 'continue' tracking as far as the plans reach")
    max_speed: float = quantity(0.5, "m/s", "bound of each UGV velocity component", POSITIVE)
    max_ugv_position: float = quantity(10.0, "m", "bound of each UGV position coordinate |x|, |y| (the workspace)", POSITIVE)
    max_payload_horizontal: float = quantity(10.0, "m", "bound of the payload's |x_P|, |y_P| (soft)", POSITIVE)
    payload_min_z: float = quantity(0.0, "m", "lowest payload height z_P, the ground (soft)")
    payload_max_z: float = quantity(10.0, "m", "highest payload height z_P (soft)")
    max_iterations: int = quantity(60, "1", "SQP iteration limit per sample (nmpc); 1 is a real-time iteration")
    time_budget: float = quantity(0.0, "s", "wall time a sample's solve may take (0: no limit): the QP solver stops "
                                  "at it (ltv: the sample falls back), the SQP keeps its last iterate (nmpc)",
                                  NON_NEGATIVE)
    defect_tolerance: float = quantity(1e-8, "1", "largest shooting gap of a converged nmpc solution", POSITIVE)
    step_damping: float = quantity(0.01, "1", "nmpc: weight of |w - w_nom|^2 on an SQP step after one that widened "
                                             "the gaps, relative to the QP Hessian's largest entry (Levenberg-Marquardt; "
                                             "0: full Gauss-Newton steps always)", NON_NEGATIVE)
    qp_solver: str = quantity("daqp", "", "QP solver: daqp (dual active set, compiled from its C sources)")
    code_generation: bool = quantity(True, "", "compile the model functions to C (cached; needs a C compiler)")

    def __post_init__(self) -> None:
        problems = []
        if self.formulation not in FORMULATIONS:
            problems.append(f"MpcSettings.formulation = {self.formulation!r}: allowed: {', '.join(FORMULATIONS)}")
        if self.stall_response not in STALL_RESPONSES:
            problems.append(f"MpcSettings.stall_response = {self.stall_response!r}: allowed: {', '.join(STALL_RESPONSES)}")
        if self.qp_solver not in QP_SOLVERS:
            problems.append(f"MpcSettings.qp_solver = {self.qp_solver!r}: allowed: {', '.join(QP_SOLVERS)}")
        for name in ("horizon", "substeps", "max_iterations"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                problems.append(f"MpcSettings.{name} = {value!r}: must be an integer >= 1")
        problems += bound_problems(self)
        if not self.latency <= self.sample_time:
            problems.append(f"MpcSettings.latency = {self.latency!r} s: must be at most sample_time = {self.sample_time!r} s")
        if not self.payload_min_z < self.payload_max_z:
            problems.append(f"MpcSettings.payload_min_z = {self.payload_min_z!r}, payload_max_z = "
                            f"{self.payload_max_z!r}: the lowest height must be below the highest")
        raise_if_problems(problems)


def mpc_setting_names() -> list[str]:
    """The MpcSettings fields Mpc.fmu takes as mpc.* parameters (the formulation is its controller.kind; the
    latency its communication step)."""
    return [f.name for f in fields(MpcSettings) if f.name not in ("formulation", "latency")]


@dataclass
class MpcResult:
    """One controller sample: the accelerations to apply next (n x 3), status, timing."""

    accelerations: np.ndarray
    status: ControllerStatus
    solve_time: float
    message: str = ""
    iterations: int = 0
    out_of_time: bool = False  # the time budget ended the solve
    heap_allocations: int = 0  # the QP solver's allocations beyond its preallocated arena (0 expected)


class MpcController:
    """Receding-horizon controller for the UGVs (see the module docstring): the settings, the model functions
    and the C controller (cosim.mpc.core) that runs each sample."""

    def __init__(self, plant: PlantParams, ugv: UgvParams, settings: MpcSettings = MpcSettings(),
                 prebuilt: tuple[Path, ...] = ()):
        self.plant, self.ugv, self.settings = plant, ugv, settings
        self.prebuilt = prebuilt  # folders of model functions compiled at the build (Mpc.fmu's), looked in first
        symbols, p = symbolic_params(plant)  # one model, its parameters an input (cosim.mpc.parametric) ...
        self.parametric = PredictionModel(symbols, ugv, settings.sample_time, settings.substeps, p)
        self.model = self.parametric.bound(plant)  # ... and bound to this plant's values
        self.n = self.model.n_ugv
        self.n_u = 3 * self.n  # tensions, then ax, ay per UGV
        self._select = self._input_selection()
        self.kept = self._kept_states()
        self.n_kept, self.n_d = len(self.kept), self.model.n_d
        self.n_x = self.n_kept + self.n_d  # the kept model states, then the disturbances (cosim.mpc.disturbance)
        self._functions = self._compile()
        self.numerics = mpc_numerics(tuple(prebuilt))  # the compiled controller (cosim.mpc.numerics)
        # [m^2/N] (cosim.mpc.numerics.MpcNumerics.compliance); nonzero: more than three tethers share the load
        self.compliance = self.numerics.compliance(self.n, plant.tethers.length, plant.tethers.stiffness)
        self.qp_constants = QpConstants.of(self)
        self.split = self.model.layout.balloon_payload.stop  # the UGV rows after x_BP are double integrators
        self.stage_solver = self._stage_solver(self.split)
        self.core = MpcCore(self.numerics, self.stage_solver, settings.formulation == "nmpc", self.layout_indices(),
                            self.n_d, self._core_settings(), ROBOT_PREFIX + "%d")
        self.durations = np.r_[settings.latency, np.full(settings.horizon - 1, settings.sample_time)]  # [s]

    def set_latency(self, latency: float) -> None:
        """Model a delay of ``latency`` [s] (0 < latency <= sample_time) from a measurement to its command."""
        self.settings = replace(self.settings, latency=float(latency))  # checks the value (ParameterError)
        self.core.config.stage.latency = self.settings.latency
        self.core.view("first_scaled")[0] = 0.0  # the first interval's balancing starts anew
        self.durations[0] = self.settings.latency

    # -- model pieces ----------------------------------------------------------------------
    def _stage_solver(self, split: int) -> StageSolver:
        """The C stage (cosim.mpc.stage) with this controller's sizes, weights, linearisation and shooting."""
        q, s = self.qp_constants, self.settings
        sizes = {"N": s.horizon, "nx": self.n_x, "nt": self.n, "ny": 5, "split": split, "sample_time": s.sample_time,
                 "latency": s.latency, "tether_length": self.plant.tethers.length,
                 "tether_stiffness": self.plant.tethers.stiffness, "length_band": LENGTH_BAND, "a_max": self.ugv.a_max}
        arrays = {"params": parameter_vector(self.plant), "compliance": self.compliance,
                  "output_weights": q.output_weights, "tension_weights": q.tension_weights,
                  "accel_hessian": q.accel_hessian, "accel_gradient_map": q.accel_gradient_map,
                  "speed_index": np.array(q.speed_index, dtype=np.intc),
                  "position_index": np.array(q.position_index, dtype=np.intc)}
        sqp = {"max_iterations": s.max_iterations, "defect_tolerance": s.defect_tolerance,
               "step_damping": s.step_damping, "substeps": s.substeps}
        return StageSolver(sizes, casadi_function(*self._linear_code), arrays, casadi_function(*self._shoot_code), sqp)

    def layout_indices(self) -> StateLayoutIndices:
        """Where the C sample reads the full state (cosim.mpc.prediction.StateLayout)."""
        at = self.model.layout
        return StateLayoutIndices(
            at.size, self.kept, at.velocities.start, at.velocities.stop - at.velocities.start,
            at.balloon_velocity.start, at.balloon_attitude.start + 2, at.balloon_rates.start + 2,
            np.array([at.ugv_index(i, f) for i in range(self.n) for f in ("x", "y")]),
            np.array([at.ugv_index(i, f) for i in range(self.n) for f in ("vx", "vy")]))

    def _core_settings(self) -> CMpcSettings:
        """The C sample's settings (csrc/mpc_controller.h, CosimMpcSettings) from this controller's."""
        s, plant = self.settings, self.plant
        return CMpcSettings(
            disturbance_gain=s.disturbance_gain, disturbance_speed=s.disturbance_speed,
            disturbance_rcond=DISTURBANCE_RCOND, liftoff_speed=s.liftoff_speed, ground_clearance=s.ground_clearance,
            min_tension=s.min_tension, stall_speed=s.stall_speed, stall_hold=int(s.stall_response == "hold"),
            max_speed=s.max_speed, max_ugv_position=s.max_ugv_position,
            max_payload_horizontal=s.max_payload_horizontal, payload_min_z=s.payload_min_z,
            payload_max_z=s.payload_max_z, slack_limit_sq=(plant.tethers.length - SLACK_MARGIN) ** 2,
            slack_ground_force=SLACK_GROUND_SHARE * plant.payload.mass * plant.environment.g, rest_rate=REST_RATE,
            runaway=RUNAWAY, min_radius=MIN_RADIUS, time_budget=s.time_budget,
            weight_formation=s.weight_formation / s.formation_scale,
            weight_heading=s.weight_heading / s.heading_scale, weight_heading_rate=s.weight_heading / s.heading_rate_scale,
            weight_speed=s.weight_ugv_speed / s.ugv_speed_scale)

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
        at = self.model.layout
        ugv = [at.ugv_index(i, f) for i in range(self.n) for f in KEPT_UGV_FIELDS]
        return np.r_[np.arange(at.balloon_payload.stop), ugv]

    def kept_index(self, i: int, field: str) -> int:
        """Where robot i's ``field`` (one of KEPT_UGV_FIELDS) sits in the optimised states."""
        return self.model.layout.balloon_payload.stop + len(KEPT_UGV_FIELDS) * i + KEPT_UGV_FIELDS.index(field)

    def reduce(self, x: np.ndarray, disturbance: np.ndarray | None = None) -> np.ndarray:
        """The optimised states of a full model state: its kept entries, then ``disturbance`` (default 0) [N]."""
        d = np.zeros(self.n_d) if disturbance is None else np.asarray(disturbance, dtype=float)
        return np.concatenate([np.asarray(x, dtype=float)[self.kept], d])

    def _compile(self) -> dict[str, DenseCall]:
        """The model functions: the C sample (cosim.mpc.core) calls mpc_linear and mpc_shoot (``_linear_code``,
        ``_shoot_code``: each function and its compiled library, None for CasADi's interpreter); for tools and
        tests, rollout (the shooting accumulated over the horizon) and outputs (y at every node), with p bound
        to this controller's values (``model_functions``)."""
        N = self.settings.horizon
        linear, step = self.model_functions()
        self.compile_reports: list[CompileReport] = []
        self._linear_code: tuple[ca.Function, Path | None] = (linear, None)
        self._shoot_code: tuple[ca.Function, Path | None] = (step, None)
        if self.settings.code_generation:
            raw_linear, raw_step = linear, step
            (linear, linear_report), (step, step_report) = (compiled(f, prebuilt=self.prebuilt) for f in (linear, step))
            self.compile_reports = [linear_report, step_report]
            self._linear_code, self._shoot_code = (raw_linear, linear_report.library), (raw_step, step_report.library)
        p = ca.DM(parameter_vector(self.plant))
        x, u, wind, dt = ca.MX.sym("x", self.n_x), ca.MX.sym("u", self.n_u), ca.MX.sym("wind", 3), ca.MX.sym("dt")
        reached, substeps = x, self.settings.substeps
        for _ in range(substeps):  # as the C shoots: ``substeps`` RK4 steps of dt / substeps
            reached = step(reached, u, wind, dt / substeps, p)
        step = ca.Function("mpc_shoot_bound", [x, u, wind, dt], [reached])
        z = ca.SX.sym("x", self.n_x)
        outputs = densified(ca.Function("mpc_outputs", [z], [self.model.output(self._full_state(z))]))
        return {"rollout": DenseCall(step.mapaccum(N)), "outputs": DenseCall(outputs.map(N))}

    def _full_state(self, z: ca.SX) -> ca.SX:
        """The full model state of optimised states z (each robot's heading and yaw rate zero: _kept_states)."""
        full = ca.SX.zeros(self.model.n_x)
        full[self.kept.tolist()] = z[:self.n_kept]
        return full

    def model_functions(self) -> tuple[ca.Function, ca.Function]:
        """The model's compiled parts, dense, with the physical parameters an input p (cosim.mpc.parametric):
        mpc_linear (x, u, wind, p) -> ([A, B, c]', y, (dy/dx)', K, (dK/dx)') of dx/dt = A x + B u + c, and
        mpc_shoot (x, u, wind, h, p) -> one RK4 step of h [s] (the C takes ``substeps`` of them per interval, so
        the compiled code serves every mpc.substeps); x the optimised states and the disturbances (dd/dt = 0),
        u the tensions and accelerations (``_input_selection``)."""
        m, p = self.parametric, self.parametric.parameters
        x, u, wind, dt = ca.SX.sym("x", self.n_x), ca.SX.sym("u", self.n_u), ca.SX.sym("wind", 3), ca.SX.sym("dt")
        u_model = ca.DM(self._select) @ u
        full, d, kept = self._full_state(x), x[self.n_kept:], self.kept.tolist()
        f, f_x, f_u, f_d = m.linearised_disturbed(full, u_model, wind, d, p)  # the full model's; the kept rows, columns:
        f = ca.vertcat(f[kept], ca.DM.zeros(self.n_d))  # dd/dt = 0
        f_x = ca.vertcat(ca.horzcat(f_x[kept, kept], f_d[kept, :]), ca.DM.zeros(self.n_d, self.n_x))
        f_u = ca.vertcat((f_u @ ca.DM(self._select))[kept, :], ca.DM.zeros(self.n_d, self.n_u))
        y, k = m.output(full, p), m.tether_lengths_sq(full, p)
        # transposed, so that DenseCall.stacked gives [A, B, c], dy/dx, dK/dx per point
        linear = ca.Function("mpc_linear", [x, u, wind, p], [ca.horzcat(f_x, f_u, f - f_x @ x - f_u @ u).T,
                                                            y, ca.jacobian(y, x).T, k, ca.jacobian(k, x).T])
        step = ca.Function("mpc_shoot", [x, u, wind, dt, p],
                           [ca.vertcat(m.rk4_step(full, u_model, wind, d, dt, [p])[kept], d)]).expand()
        return densified(linear), densified(step)

    def rollout(self, x0: np.ndarray, inputs: np.ndarray, wind: np.ndarray) -> np.ndarray:
        """x_1..x_N of the nonlinear prediction from x0 under inputs (N, n_u), over ``durations``."""
        return self._functions["rollout"](x0, np.asarray(inputs).T, wind, self.durations[None, :])[0].T

    # -- what carries over from one sample to the next (the C controller's memory) -----------
    @property
    def plan_u(self) -> np.ndarray | None:
        """(N, n_u): the last plan's tensions [N] and accelerations [m/s^2] (None before the first)."""
        return self.core.view("plan_u").reshape(self.settings.horizon, self.n_u).copy() if self.core.flag("have_plan") \
            else None

    @property
    def plan_x(self) -> np.ndarray | None:
        """(N, n_x): the last plan's optimised states x_1..x_N (None before the first)."""
        return self.core.view("plan_x").reshape(self.settings.horizon, self.n_x).copy() if self.core.flag("have_plan") \
            else None

    @property
    def committed(self) -> np.ndarray:
        """(2 n,) [m/s^2]: the accelerations applying during the current sample."""
        return self.core.view("committed").copy()

    @property
    def previous_tensions(self) -> np.ndarray | None:
        """(n,) [N]: the tensions of the plan applying now (None before the first plan)."""
        return self.core.view("previous_tensions").copy() if self.core.flag("have_tensions") else None

    @property
    def estimate(self) -> np.ndarray:
        """(n_d,): the disturbance estimate (cosim.mpc.prediction.DISTURBANCE_FIELDS) [N, N m]."""
        return self.core.view("estimate").copy()

    def balancing(self) -> tuple[np.ndarray, np.ndarray]:
        """The zero-order holds' balancing D (cosim.mpc.discretise) of the first interval and of the others."""
        first, rest = (int(self.core.view(n)[0]) for n in ("first_scaled", "scaled"))
        return self.core.view("first_scale")[:first].copy(), self.core.view("scale")[:rest].copy()

    def predicted_outputs(self) -> np.ndarray:
        """(N, 5): y = [r_P, dTheta_P] of the last plan's states (the model's payload, the output offset not
        added)."""
        plan = self.plan_x
        return np.zeros((0, 5)) if plan is None else self._functions["outputs"](plan.T)[0].T

    def memory(self) -> dict:
        """Everything a later sample depends on, as plain lists (an FMU state saves it)."""
        return {"block": self.core.memory.tolist()}

    def restore(self, memory: dict) -> None:
        """Continue from ``memory()``: the later samples give bit for bit the same results."""
        block = np.asarray(memory["block"], dtype=float)
        if block.shape != self.core.memory.shape:
            raise ValueError(f"an MPC memory of {block.size} values, this controller's has {self.core.memory.size}")
        self.core.memory[:] = block

    # -- one sample ------------------------------------------------------------------------
    def solve(self, x0: np.ndarray, references: np.ndarray, wind: np.ndarray | None = None,
              payload_position: np.ndarray | None = None, ground_force: float = 0.0) -> MpcResult:
        """Accelerations for the next sample from state x0 and previewed references (N x 3) [m] (in C:
        csrc/mpc_controller.c, cosim_mpc_sample).

        ``payload_position`` [m], if measured, sets the output disturbance: the difference between it and
        the model's payload (the rigid pendulum of x0) is added to the model's payload over the horizon,
        in the tracking and in the payload box. It is the payload's string stretch in flight (under a
        millimetre), and its slack while the payload rests on the ground (the model's payload hangs below
        the ground; the real one is on it). ``ground_force`` [N], the ground's measured normal force on
        the payload, tells a slack string: more than SLACK_GROUND_SHARE of the model payload's weight (a
        payload string shorter than the model's lifts the measured payload above the model's by as much as
        a slack one, so the height cannot tell); the references then rise from the measured payload at
        ``liftoff_speed`` at most, so that the string comes taut slowly (docs/model.md).
        """
        started = time.perf_counter()
        wind = np.zeros(3) if wind is None else wind
        outcome = self.core.sample(x0, references, wind, payload_position, ground_force)
        return MpcResult(outcome.accelerations, outcome.status, time.perf_counter() - started, outcome.message,
                         outcome.iterations, outcome.out_of_time, outcome.heap_allocations)

    def stopped_robots(self) -> list[int]:
        """The 0-based robots found stopped (cosim.mpc.stall)."""
        return [i for i, flag in enumerate(self.core.view("stopped")) if flag != 0.0]

    def hold_point(self) -> np.ndarray | None:
        """[m]: the measured payload when the first robot was found stopped (None: none found)."""
        return self.core.view("hold_point").copy() if self.core.flag("have_hold") else None


@dataclass(frozen=True)
class QpConstants:
    """The parts of the QP that do not change from sample to sample (csrc/mpc_controller.h,
    cosim_mpc_qp_constants), and where the robots' speeds and positions sit in the optimised states."""

    output_weights: np.ndarray  # W_y, diagonal (5)
    tension_weights: np.ndarray  # W_T, diagonal (n)
    accel_hessian: np.ndarray  # D' W_a^2 D over w = a_1..a_{N-1} (a_0 committed)
    accel_gradient_map: np.ndarray  # D' W_a^2 e_1: the a_0 term of the change cost's gradient
    speed_index: list[int]  # vx, vy of every UGV in the optimised states
    position_index: list[int]  # x, y of every UGV

    @classmethod
    def of(cls, c: MpcController) -> QpConstants:
        """The constants of controller c's settings."""
        s, n = c.settings, c.n
        weights = (s.weight_position / s.position_scale, s.weight_swing_rate / s.swing_rate_scale,
                   s.weight_tension_change / s.tension_scale, s.weight_accel_change / s.accel_scale)
        return cls(*c.numerics.qp_constants(s.horizon, n, weights),
                   [c.kept_index(i, f) for i in range(n) for f in ("vx", "vy")],
                   [c.kept_index(i, f) for i in range(n) for f in ("x", "y")])
