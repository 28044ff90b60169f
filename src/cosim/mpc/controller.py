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

import ctypes
import time
from pathlib import Path
from dataclasses import dataclass, field, replace
from typing import Literal

import casadi as ca
import numpy as np
from threadpoolctl import ThreadpoolController

from ..parameters import NON_NEGATIVE, POSITIVE, Bounds, PlantParams, UgvParams, bound_problems, quantity, raise_if_problems
from .codegen import CompileReport, DenseCall, compiled, densified
from .parametric import parameter_vector, symbolic_params
from .discretise import ZeroOrderHold
from .numerics import RowLimits, mpc_numerics
from ..controller_status import ControllerStatus
from .disturbance import RCOND as DISTURBANCE_RCOND
from .disturbance import DisturbanceObserver
from .formation import FormationReference, StateCost
from .prediction import PredictionModel, taut_compliance
from .stall import STALL_RESPONSES, StallMonitor, StallResponse
from .qp import QP_SOLVERS, difference_operator
from .stage import CSqpSettings, StageSolver, casadi_function
from ..robot_layout import robot_name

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
    defect_tolerance: float = quantity(1e-8, "1", "largest shooting gap of a converged nmpc solution", POSITIVE)
    step_damping: float = quantity(0.01, "1", "nmpc: weight of |w - w_nom|^2 on an SQP step after one that widened "
                                             "the gaps, relative to the QP Hessian's largest entry (Levenberg-Marquardt; "
                                             "0: full Gauss-Newton steps always)", NON_NEGATIVE)
    qp_solver: str = quantity("daqp", "", "QP solver: daqp (dual active set, compiled from its C sources)")
    code_generation: bool = quantity(True, "", "compile the model functions to C (cached; needs a C compiler)")
    blas_threads: int = quantity(1, "1", "BLAS threads during a solve (its matrices are small: more gain nothing)")

    def __post_init__(self) -> None:
        problems = []
        if self.formulation not in FORMULATIONS:
            problems.append(f"MpcSettings.formulation = {self.formulation!r}: allowed: {', '.join(FORMULATIONS)}")
        if self.stall_response not in STALL_RESPONSES:
            problems.append(f"MpcSettings.stall_response = {self.stall_response!r}: allowed: {', '.join(STALL_RESPONSES)}")
        if self.qp_solver not in QP_SOLVERS:
            problems.append(f"MpcSettings.qp_solver = {self.qp_solver!r}: allowed: {', '.join(QP_SOLVERS)}")
        for name in ("horizon", "substeps", "max_iterations", "blas_threads"):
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


@dataclass
class MpcResult:
    """One controller sample: the accelerations to apply next (n x 3), status, timing, prediction."""

    accelerations: np.ndarray
    status: ControllerStatus
    solve_time: float
    message: str = ""
    iterations: int = 0
    predicted_outputs: np.ndarray = field(default_factory=lambda: np.zeros((0, 5)))


class MpcController:
    """Receding-horizon controller for the UGVs (see the module docstring)."""

    def __init__(self, plant: PlantParams, ugv: UgvParams, settings: MpcSettings = MpcSettings(),
                 prebuilt: tuple[Path, ...] = ()):
        self.plant, self.ugv, self.settings = plant, ugv, settings
        self.prebuilt = prebuilt  # folders of model functions compiled at the build (Mpc.fmu's), looked in first
        symbols, p = symbolic_params(plant)  # one model, its parameters an input (cosim.mpc.parametric) ...
        self.parametric = PredictionModel(symbols, ugv, settings.sample_time, settings.substeps, p)
        self.model = self.parametric.bound(plant)  # ... and bound to this plant's values
        self.n = self.model.n_ugv
        self.n_u = 3 * self.n  # tensions, then ax, ay per UGV
        self.compliance = taut_compliance(plant)  # [m^2/N]; nonzero: more than three tethers share the load
        self._select = self._input_selection()
        self.kept = self._kept_states()
        self.n_kept, self.n_d = len(self.kept), self.model.n_d
        self.n_x = self.n_kept + self.n_d  # the kept model states, then the disturbances (cosim.mpc.disturbance)
        self.observer = DisturbanceObserver(settings.disturbance_gain, self.n_d)
        self.stalls = StallMonitor(settings.stall_speed, self.n)
        self._functions = self._compile()
        self.qp_constants = _QpConstants.of(self)
        # the UGV rows after x_BP are double integrators
        self.numerics = mpc_numerics(tuple(prebuilt))  # the compiled building blocks (cosim.mpc.numerics)
        split = self.model.layout.balloon_payload.stop
        self.zero_order_hold = ZeroOrderHold(settings.sample_time, split, self.numerics)
        self.first_hold = ZeroOrderHold(settings.latency, split, self.numerics)
        self.stage_solver = self._stage_solver(split)
        self.durations = np.r_[settings.latency, np.full(settings.horizon - 1, settings.sample_time)]  # [s]
        self._blas = ThreadpoolController()  # small matrices: a second BLAS thread gains nothing (bench ablation)
        self._plan_u: np.ndarray | None = None  # (N, n_u)
        self._plan_x: np.ndarray | None = None  # (N, n_x): x_1..x_N of the optimised states
        self.committed = np.zeros(2 * self.n)  # accelerations applying during the current sample
        self.previous_tensions: np.ndarray | None = None
        self.formation: FormationReference | None = None  # what FormationCost holds: the first sample's
        self.state_cost: StateCost | None = None
        self.output_offset = np.zeros(3)  # measured payload less the model's, this sample [m] (``solve``)

    def set_latency(self, latency: float) -> None:
        """Model a delay of ``latency`` [s] (0 < latency <= sample_time) from a measurement to its command."""
        self.settings = replace(self.settings, latency=float(latency))  # checks the value (ParameterError)
        self.first_hold = ZeroOrderHold(self.settings.latency, self.model.layout.balloon_payload.stop, self.numerics)
        self.stage_solver.set_latency(self.settings.latency)
        self.durations[0] = self.settings.latency

    # -- model pieces ----------------------------------------------------------------------
    def _stage_solver(self, split: int) -> StageSolver:
        """The C stage (cosim.mpc.stage) with this controller's sizes, weights and linearisation."""
        q, s = self.qp_constants, self.settings
        sizes = {"N": s.horizon, "nx": self.n_x, "nt": self.n, "ny": 5, "split": split, "sample_time": s.sample_time,
                 "latency": s.latency, "tether_length": self.plant.tethers.length,
                 "tether_stiffness": self.plant.tethers.stiffness, "length_band": LENGTH_BAND, "a_max": self.ugv.a_max}
        arrays = {"params": parameter_vector(self.plant), "compliance": self.compliance,
                  "output_weights": q.output_weights, "tension_weights": q.tension_weights,
                  "accel_hessian": q.accel_hessian, "accel_gradient_map": q.accel_gradient_map,
                  "speed_index": np.array(q.speed_index, dtype=np.intc),
                  "position_index": np.array(q.position_index, dtype=np.intc)}
        return StageSolver(self.numerics, sizes, casadi_function(*self._linear_code), arrays,
                           casadi_function(*self._shoot_code))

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
        """The model functions the Python part of a sample calls, with p bound to this controller's values
        (``model_functions``): step_one (x, u, wind, dt) -> the RK4 shooting over dt [s], rollout (the same
        accumulated over the horizon) and outputs (y at every node); the C stage (cosim.mpc.stage) calls
        mpc_linear and mpc_shoot itself (``_linear_code``, ``_shoot_code``)."""
        N = self.settings.horizon
        linear, step = self.model_functions()
        self.compile_reports: list[CompileReport] = []
        # for the C stage (cosim.mpc.stage): each function and its compiled library (None: the interpreter's)
        self._linear_code: tuple[ca.Function, Path | None] = (linear, None)
        self._shoot_code: tuple[ca.Function, Path | None] = (step, None)
        if self.settings.code_generation:
            raw_linear, raw_step = linear, step
            (linear, linear_report), (step, step_report) = (compiled(f, prebuilt=self.prebuilt) for f in (linear, step))
            self.compile_reports = [linear_report, step_report]
            self._linear_code, self._shoot_code = (raw_linear, linear_report.library), (raw_step, step_report.library)
        p = ca.DM(parameter_vector(self.plant))
        x, u, wind, dt = ca.MX.sym("x", self.n_x), ca.MX.sym("u", self.n_u), ca.MX.sym("wind", 3), ca.MX.sym("dt")
        step = ca.Function("mpc_shoot_bound", [x, u, wind, dt], [step(x, u, wind, dt, p)])
        z = ca.SX.sym("x", self.n_x)
        outputs = densified(ca.Function("mpc_outputs", [z], [self.model.output(self._full_state(z))]))
        return {"step_one": DenseCall(step), "rollout": DenseCall(step.mapaccum(N)), "outputs": DenseCall(outputs.map(N))}

    def _full_state(self, z: ca.SX) -> ca.SX:
        """The full model state of optimised states z (each robot's heading and yaw rate zero: _kept_states)."""
        full = ca.SX.zeros(self.model.n_x)
        full[self.kept.tolist()] = z[:self.n_kept]
        return full

    def model_functions(self) -> tuple[ca.Function, ca.Function]:
        """The model's compiled parts, dense, with the physical parameters an input p (cosim.mpc.parametric):
        mpc_linear (x, u, wind, p) -> ([A, B, c]', y, (dy/dx)', K, (dK/dx)') of dx/dt = A x + B u + c, and
        mpc_shoot (x, u, wind, dt, p) -> the RK4 shooting over dt [s]; x the optimised states and the
        disturbances (dd/dt = 0), u the tensions and accelerations (``_input_selection``)."""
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
                           [ca.vertcat(m.shoot_disturbed(full, u_model, wind, d, dt, p)[kept], d)]).expand()
        return densified(linear), densified(step)

    def rollout(self, x0: np.ndarray, inputs: np.ndarray, wind: np.ndarray) -> np.ndarray:
        """x_1..x_N of the nonlinear prediction from x0 under inputs (N, n_u), over ``durations``."""
        return self._functions["rollout"](x0, np.asarray(inputs).T, wind, self.durations[None, :])[0].T

    # -- what carries over from one sample to the next ---------------------------------------
    def memory(self) -> dict:
        """Everything a later sample depends on, as plain lists (an FMU state saves it)."""
        def listed(array):
            return None if array is None else np.asarray(array).tolist()
        return {"plan_u": listed(self._plan_u), "plan_x": listed(self._plan_x), "committed": listed(self.committed),
                "previous_tensions": listed(self.previous_tensions),
                "balancing": listed(self.zero_order_hold.state_scale),
                "first_balancing": listed(self.first_hold.state_scale),
                "formation": None if self.formation is None else self.formation.as_data(),
                "disturbance": self.observer.as_data(), "stalls": self.stalls.as_data()}

    def restore(self, memory: dict) -> None:
        """Continue from ``memory()``: the later samples give bit for bit the same results."""
        def array(value):
            return None if value is None else np.array(value, dtype=float)
        self._plan_u, self._plan_x = array(memory["plan_u"]), array(memory["plan_x"])
        self.committed = array(memory["committed"])
        self.previous_tensions = array(memory["previous_tensions"])
        self.zero_order_hold.state_scale = array(memory["balancing"])
        self.first_hold.state_scale = array(memory["first_balancing"])
        self.observer.restore(memory["disturbance"])
        self.stalls.restore(memory["stalls"])
        formation = memory.get("formation")
        self.hold_formation(None if formation is None else FormationReference.from_data(formation))

    def hold_formation(self, reference: FormationReference | None) -> None:
        """Make ``reference`` the formation and heading the cost holds (module docstring)."""
        s = self.settings
        self.formation = reference
        weights = {"formation": s.weight_formation / s.formation_scale, "heading": s.weight_heading / s.heading_scale,
                   "heading_rate": s.weight_heading / s.heading_rate_scale, "speed": s.weight_ugv_speed / s.ugv_speed_scale}
        self.state_cost = None if reference is None else StateCost.build(reference, weights, self.kept_index, self.n_x)

    def formation_of(self, x: np.ndarray) -> FormationReference:
        """The formation and balloon heading of a full state x."""
        at = self.model.layout
        positions = [[x[at.ugv_index(i, "x")], x[at.ugv_index(i, "y")]] for i in range(self.n)]
        return FormationReference.of(np.array(positions), float(x[at.balloon_attitude][2]))

    # -- one sample ------------------------------------------------------------------------
    def solve(self, x0: np.ndarray, references: np.ndarray, wind: np.ndarray | None = None,
              payload_position: np.ndarray | None = None, ground_force: float = 0.0) -> MpcResult:
        """Accelerations for the next sample from state x0 and previewed references (N x 3) [m].

        ``payload_position`` [m], if measured, sets the output disturbance: the difference between it and
        the model's payload (the rigid pendulum of x0) is added to the model's payload over the horizon,
        in the tracking and in the payload box. It is the payload's string stretch in flight (under a
        millimetre), and its slack while the payload rests on the ground (the model's payload hangs below
        the ground; the real one is on it). ``ground_force`` [N], the ground's measured normal force on
        the payload, tells a slack string (``string_slack``).
        """
        with self._blas.limit(limits=self.settings.blas_threads, user_api="blas"):
            return self._solve(x0, references, wind, payload_position, ground_force)

    def _solve(self, x0: np.ndarray, references: np.ndarray, wind: np.ndarray | None,
               payload_position: np.ndarray | None, ground_force: float) -> MpcResult:
        started = time.perf_counter()
        s = self.settings
        wind = np.zeros(3) if wind is None else np.asarray(wind, dtype=float)
        x0 = np.asarray(x0, dtype=float)
        if not np.all(np.isfinite(x0)):
            bad = [k for k in range(len(x0)) if not np.isfinite(x0[k])]
            return self._finish(self._fallback(x0, f"state entries {bad} are not finite", 0), started)
        model_payload = np.asarray(self.model.output(x0)).ravel()[0:3]  # the rigid pendulum's payload [m]
        self.output_offset = self._output_offset(model_payload, payload_position)
        measured_payload = model_payload + self.output_offset
        self.stalls.check(self._robot_velocities(x0), measured_payload)
        self.committed = self.committed * self.moving_axes()  # a stopped robot does not move under it
        if self.stalls.hold_point is not None and s.stall_response == "hold":
            references = np.tile(self.stalls.hold_point, (s.horizon, 1))
        refs = np.zeros((s.horizon, 5))
        slack = self.string_slack(ground_force)
        refs[:, 0:3] = self._lift_off(measured_payload, np.asarray(references, dtype=float), slack) - self.output_offset
        if self.formation is None:
            self.hold_formation(self.formation_of(x0))
        if self.previous_tensions is None:
            t_prev, trim = self._static_balance(x0, wind)
            self._start_estimate(x0, trim)
        else:
            t_prev = self.previous_tensions
        z0 = self._estimate(x0, measured_payload[2])
        stage = QpStage(self, z0, refs, t_prev, wind)
        u_nom, x_nom = self._nominal(z0, t_prev, wind)
        try:
            if s.formulation == "nmpc":
                u_nom, x_nom, message, iterations = self._sqp(stage, u_nom, x_nom)
            else:
                (u_nom, x_nom, message), iterations = stage.solve(u_nom, x_nom, None), 1
            ok = u_nom is not None
        except (ValueError, np.linalg.LinAlgError) as error:
            ok, message, iterations = False, f"{type(error).__name__}: {error}", 0
        if ok and np.all(np.isfinite(u_nom)) and np.all(np.isfinite(x_nom)):
            self._plan_u, self._plan_x = u_nom, x_nom
            self.previous_tensions = u_nom[0, 0:self.n].copy()
            self._expect(stage, u_nom, x_nom, wind)
            result = self._result(*self._solved(message, stage.softened), iterations)
        else:
            self.observer.forget()
            self.stalls.expect(None)
            result = self._fallback(x0, message, iterations)
        return self._finish(result, started)

    def _robot_velocities(self, x0: np.ndarray) -> np.ndarray:
        """(n, 2) [m/s]: each robot's measured velocity in a full state x0."""
        at = self.model.layout
        return np.array([[x0[at.ugv_index(i, "vx")], x0[at.ugv_index(i, "vy")]] for i in range(self.n)])

    def moving_axes(self) -> np.ndarray:
        """(2 n,) 1 for the ax, ay of a robot that follows its commands, 0 for one found stopped (cosim.mpc.stall)."""
        return np.repeat(self.stalls.moving(), 2)

    def _solved(self, message: str, softened: bool) -> tuple[ControllerStatus, str]:
        """The status and message of a solved sample: ROBOT_STOPPED while a robot is planned standing still,
        SOFT_BOUNDS if only a plan with the tension bounds soft was found (``softened``)."""
        if not self.stalls.stopped:
            return (ControllerStatus.SOFT_BOUNDS if softened else ControllerStatus.OK), message
        robots = ", ".join(robot_name(i + 1) for i in sorted(self.stalls.stopped))
        then = ("holding the payload at " + ", ".join(f"{v:.3f}" for v in self.stalls.hold_point) + " m"
                if self.settings.stall_response == "hold" else "tracking on")
        return ControllerStatus.ROBOT_STOPPED, (f"{robots} stopped following the commands (slower than half the "
                                                f"planned speed and by more than {self.settings.stall_speed:g} m/s): "
                                                f"planned standing still, {then}")

    def string_slack(self, ground_force: float) -> bool:
        """Whether the payload's string is slack: the ground carries more than SLACK_GROUND_SHARE of the model
        payload's weight m_P g [N] (what the physics says; a payload string shorter than the model's lifts the
        measured payload above the model's by as much as a slack one, so the height cannot tell)."""
        weight = self.plant.payload.mass * self.plant.environment.g
        return bool(np.isfinite(ground_force) and ground_force > SLACK_GROUND_SHARE * weight)

    def _lift_off(self, measured: np.ndarray, references: np.ndarray, slack: bool) -> np.ndarray:
        """The references (N, 3) [m], while the payload's string is ``slack``: held over the measured payload,
        rising from it at ``liftoff_speed`` at most, so that the string comes taut slowly and the snatch stays
        small (docs/model.md)."""
        if not slack:
            return references
        times = self.durations.cumsum()  # [s] from now to each node
        lifted = references.copy()
        lifted[:, 0:2] = measured[0:2]
        lifted[:, 2] = np.minimum(references[:, 2], measured[2] + self.settings.liftoff_speed * times)
        return lifted

    def _output_offset(self, model_payload: np.ndarray, payload_position: np.ndarray | None) -> np.ndarray:
        """The measured payload position less the model's [m] (``solve``); zero if not measured or not finite."""
        if payload_position is None or not np.all(np.isfinite(payload_position)):
            return np.zeros(3)
        return np.asarray(payload_position, dtype=float) - model_payload

    def _bridged(self) -> bool:
        """Whether the latency is shorter than a sample (the observer then compares at t_k + tau)."""
        s = self.settings
        return s.horizon > 1 and s.latency < s.sample_time * (1.0 - 1e-9)

    def _expect(self, stage: QpStage, u_nom: np.ndarray, x_nom: np.ndarray, wind: np.ndarray) -> None:
        """Tell the observer the plan's node next to the next measurement (cosim.mpc.disturbance)."""
        node = 1 if self._bridged() else 0
        transition = stage.transitions[0]
        if node:
            transition = stage.transitions[1] @ transition
        rows = self.model.layout.balloon_payload
        self.observer.remember(x_nom[node], u_nom[1] if node else None, wind, transition[rows, self.n_kept:])
        # each robot's velocity at the next sample: at x_1 (t + tau), then under a_1 for T_s - tau
        velocities = np.array([[x_nom[0, self.kept_index(i, f)] for f in ("vx", "vy")] for i in range(self.n)])
        if node:
            velocities += u_nom[1, self.n:].reshape(self.n, 2) * (self.settings.sample_time - self.settings.latency)
        self.stalls.expect(velocities)

    def _start_estimate(self, x0: np.ndarray, trim: np.ndarray) -> None:
        """At the first sample, the disturbances that make a state at rest a rest state of the model (the trim
        before a move; cosim.mpc.disturbance), if the balloon and payload are at rest (every rate below REST_RATE)."""
        if self.observer.active and np.abs(x0[self.model.layout.velocities]).max() < REST_RATE:
            self.observer.estimate = trim.copy()

    def _estimate(self, x0: np.ndarray, payload_height: float) -> np.ndarray:
        """The optimised start state: x0's kept entries and the disturbance estimate, updated from x0
        (cosim.mpc.disturbance; held while the measured ``payload_height`` [m] is near the ground)."""
        observer, measured = self.observer, self.reduce(x0, self.observer.estimate)
        if payload_height < self.settings.payload_min_z + self.settings.ground_clearance:
            observer.forget()
        elif observer.ready:
            if observer.bridge_inputs is not None:
                measured = self._functions["step_one"](measured, observer.bridge_inputs, observer.wind,
                                                       self.settings.latency)[0].ravel()
            rows = self.model.layout.balloon_payload
            speed = float(np.linalg.norm(x0[self.model.layout.balloon_velocity]))
            observer.update(measured[rows] - observer.expected[rows], speed / self.settings.disturbance_speed)
        return self.reduce(x0, observer.estimate)

    def _sqp(self, stage: QpStage, u_nom, x_nom):
        """nmpc: QP steps about the latest iterate until the largest shooting gap is below
        ``defect_tolerance`` or ``max_iterations``; (U, X, message, iterations), U None on failure.

        Levenberg-Marquardt damping on the steps: none while the gaps shrink; after a step that
        widened the largest gap, a proximal weight of ``step_damping`` (ten times more after each
        further widening, a tenth after each narrowing). The loop is C (csrc/mpc_stage.c, cosim_sqp_solve).
        """
        s = self.settings
        settings = CSqpSettings(self.stage_solver.shoot, s.max_iterations, s.defect_tolerance, s.step_damping)
        return stage.sqp(u_nom, x_nom, settings)

    def _finish(self, result: MpcResult, started: float) -> MpcResult:
        self.committed = result.accelerations[:, 0:2].ravel().copy()
        result.solve_time = time.perf_counter() - started
        return result

    def _static_balance(self, x0: np.ndarray, wind: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Tensions [N] and disturbances that hold the balloon and payload still in state x0 (the first sample).

        The accelerations are affine in both, ddq = f0 + B_T T + B_d d: T is the least-squares zero
        (clipped to at least ``min_tension``: the previous tensions of the first input-change cost), and
        d the least-squares zero of what T leaves, in the directions the tensions cannot take up
        (cosim.mpc.disturbance's cut-off).
        """
        accelerations = self.model.layout.velocities  # their rows of dx/dt: ddq of the balloon and payload
        u0, d0 = np.zeros(self.model.n_u), np.zeros(self.n_d)

        def ddq(u, d):
            return np.asarray(self.model.ode_disturbed(x0, u, wind, d)).ravel()[accelerations]

        f0 = ddq(u0, d0)
        b_t = np.column_stack([ddq(np.eye(self.model.n_u)[i], d0) - f0 for i in range(self.n)])
        b_d = np.column_stack([ddq(u0, np.eye(self.n_d)[k]) - f0 for k in range(self.n_d)])
        tensions, *_ = np.linalg.lstsq(b_t, -f0, rcond=None)
        untaken = np.eye(len(f0)) - b_t @ np.linalg.pinv(b_t)
        disturbance, *_ = np.linalg.lstsq(untaken @ b_d, -(untaken @ (f0 + b_t @ tensions)), rcond=DISTURBANCE_RCOND)
        return np.maximum(tensions, self.settings.min_tension), disturbance

    def _nominal(self, x0: np.ndarray, t_prev: np.ndarray, wind: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Shifted previous plan (inputs and prediction), or holding the committed command."""
        N = self.settings.horizon
        if self._plan_u is not None:
            u = np.vstack([self._plan_u[1:], self._plan_u[-1:]])
            x = np.vstack([self._plan_x[1:], self._plan_x[-1:]])
        else:
            u = np.tile(np.concatenate([t_prev, np.zeros(2 * self.n)]), (N, 1))
            x = None
        u[:, self.n:] *= self.moving_axes()[None, :]
        u[0, self.n:] = self.committed
        if x is None or self.settings.formulation == "nmpc":
            with np.errstate(over="ignore", invalid="ignore"):
                rolled = self.rollout(x0, u, wind)
            # a rollout under held tensions can run away (nothing keeps the tethers taut in it): then the
            # held state is the nominal trajectory (seen: a balloon far lighter than its model, at its first sample)
            x = rolled if np.all(np.isfinite(rolled)) and np.abs(rolled - x0).max() < RUNAWAY else np.tile(x0, (len(u), 1))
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
            result = self._result(ControllerStatus.FALLBACK, f"solve failed ({message}): shifted previous plan", iterations)
            return result
        at = self.model.layout
        velocities = np.nan_to_num(np.array([[x0[at.ugv_index(i, "vx")], x0[at.ugv_index(i, "vy")]] for i in range(self.n)]))
        brake = np.clip(-velocities / self.settings.sample_time, -self.ugv.a_max, self.ugv.a_max)
        return MpcResult(np.column_stack([brake, np.zeros(self.n)]), ControllerStatus.STOPPING, 0.0,
                         f"solve failed ({message}): braking to rest", iterations)




class QpStage:
    """The QP of one sample about a nominal trajectory (cosim.mpc.qp), solved in C (csrc/mpc_stage.c).

    The model is linearised at (x_k^nom, u_k^nom), k = 0..N-1 (x_0^nom = x0) and
    discretised exactly: x_{k+1} = A_k x_k + B_k u_k + d_k, with d_k the exact affine
    term (ltv) or, with the nonlinear shooting F_k = F(x_k^nom, u_k^nom) given (nmpc),
    d_k = F_k - A_k x_k^nom - B_k u_k^nom, so that the QP's dynamics are exact at the
    nominal point. Outputs and tether lengths are linearised at x_{k+1}^nom; the
    tensions follow from the taut tethers and the states from the dynamics, which
    leaves the accelerations a_1..a_{N-1} as the QP's variables.

    The general rows (tension, speed, position and payload bounds, and a slack tether's length) are added
    lazily: the QP is solved with the acceleration bounds and the rows whose nominal value is near a bound;
    if that solution breaks a row left out, again with every row. A solution that keeps every bound is the
    optimum of the whole QP. If none keeps them, the tension bounds become soft (``softened``): the plan that
    comes nearest to them, recovering within the sample (a plant that differs from the model, a robot found
    stopped whose tether goes slack). Not from a measurement whose tether lengths are far from the model's
    (``plausible``: a master's all-zero first values gave a plan that drove the robots inwards at a_max).
    Otherwise a QP without a solution is a failed solve (the controller falls back).

    The tethers' effective lengths the taut rows hold are measured, not taken from the model, at the first
    solve of the sample (csrc/mpc_stage.c, effective_lengths), and kept for its later SQP iterations: a plant
    tether 1 % shorter than ``tether.length`` made every rigid taut row ask for a 4 cm stretch at once (no
    plan had non-negative tensions). Rigid rows (three tethers) hold K_i = K_i(x0); elastic rows (more than
    three) K_i = L_i^2 + e_i T_i, so L_i = sqrt(K_i(x0)) - T_i / k with T_i the tensions of the plan now
    applying. A length further than LENGTH_BAND from the model's (a slack tether; a master's all-zero first
    measurement) and a tether let go slack (cosim.mpc.stall) keep the model's length.
    """

    def __init__(self, controller: MpcController, x0, refs, t_prev, wind):
        c = controller
        self.c, self.x0, self.refs, self.wind, self.t_prev = c, x0, refs, wind, t_prev
        # K the taut rows hold [m^2], set at the first solve of the sample, and whether plausible
        self.lengths = {"lengths_sq": np.zeros(c.n), "have": False, "plausible": False}
        self.transitions: np.ndarray | None = None  # dx_{k+1}/dx_k of the latest prediction, tensions eliminated
        self.softened = False  # whether the last solution needed the tension bounds soft (``solve``)
        self.N = c.settings.horizon

    @property
    def lengths_sq(self) -> np.ndarray:
        """The squared lengths [m^2] the taut rows hold (after the first ``solve``)."""
        return self.lengths["lengths_sq"]

    def _data(self, u_nom, x_nom, shooting) -> dict:
        """What the C stage takes (cosim.mpc.stage.StageSolver.solve) for this sample's QP about u_nom, x_nom."""
        c, s = self.c, self.c.settings
        offset = c.output_offset  # the box is for the measured payload: the model's is offset from it
        limits = RowLimits(s.min_tension, s.max_speed, s.max_ugv_position,
                           (ctypes.c_double * 3)(*(np.array([-s.max_payload_horizontal, -s.max_payload_horizontal,
                                                             s.payload_min_z]) - offset)),
                           (ctypes.c_double * 3)(*(np.array([s.max_payload_horizontal, s.max_payload_horizontal,
                                                             s.payload_max_z]) - offset)),
                           (c.plant.tethers.length - SLACK_MARGIN) ** 2)
        stopped = np.zeros(c.n, dtype=bool)
        stopped[sorted(c.stalls.stopped)] = True
        return {"x0": self.x0, "u_nom": u_nom, "x_nom": x_nom, "shooting": shooting, "wind": self.wind,
                "refs": self.refs, "t_prev": self.t_prev, "committed": c.committed, "stopped": stopped,
                "state_rows": c.state_cost.rows, "state_targets": c.state_cost.targets, "limits": limits}

    def solve(self, u_nom, x_nom, shooting, damping: float = 0.0):
        """(U (N, nu), X (N, nx), message), or (None, None, message) when the QP has no solution (class
        docstring); ``damping`` the nmpc step's Levenberg-Marquardt weight, relative to the Hessian."""
        c = self.c
        outcome = c.stage_solver.solve(self._data(u_nom, x_nom, shooting), self.lengths,
                                       (c.first_hold, c.zero_order_hold), damping)
        self.transitions, self.softened = outcome.transitions, outcome.softened
        return outcome.u, outcome.x, outcome.message

    def sqp(self, u_nom, x_nom, settings: CSqpSettings):
        """(U, X, message, iterations) of the nmpc loop from u_nom, x_nom (MpcController._sqp)."""
        c = self.c
        outcome = c.stage_solver.sqp(self._data(u_nom, x_nom, None), self.lengths, (c.first_hold, c.zero_order_hold),
                                     settings)
        self.transitions, self.softened = outcome.transitions, outcome.softened
        return outcome.u, outcome.x, outcome.message, outcome.iterations


@dataclass(frozen=True)
class _QpConstants:
    """The parts of the QP that do not change from sample to sample."""

    output_weights: np.ndarray  # W_y, diagonal (5)
    tension_weights: np.ndarray  # W_T, diagonal (n)
    accel_hessian: np.ndarray  # D' W_a^2 D over w = a_1..a_{N-1} (a_0 committed)
    accel_gradient_map: np.ndarray  # D' W_a^2 e_1: the a_0 term of the change cost's gradient
    speed_index: list[int]  # vx, vy of every UGV in the optimised states
    position_index: list[int]  # x, y of every UGV
    lower: np.ndarray  # acceleration bounds of w
    upper: np.ndarray

    @classmethod
    def of(cls, c: MpcController) -> _QpConstants:
        s, n, N = c.settings, c.n, c.settings.horizon
        output_weights = np.r_[[s.weight_position / s.position_scale] * 3, [s.weight_swing_rate / s.swing_rate_scale] * 2]
        tension_weights = np.full(n, s.weight_tension_change / s.tension_scale)
        accel_weights = np.tile(np.full(2 * n, s.weight_accel_change / s.accel_scale), N - 1)
        # (a_k - a_{k-1}) for k = 1..N-1: D w - [a_0; 0; ...]
        difference = accel_weights[:, None] * difference_operator(N - 1, 2 * n)
        first = np.zeros(((N - 1) * 2 * n, 2 * n))
        first[:2 * n] = np.eye(2 * n)[:len(first)]  # no rows with a horizon of one sample
        a_max = np.full((N - 1) * 2 * n, c.ugv.a_max)
        return cls(output_weights, tension_weights, difference.T @ difference,
                   difference.T @ (accel_weights[:, None] * first),
                   [c.kept_index(i, f) for i in range(n) for f in ("vx", "vy")],
                   [c.kept_index(i, f) for i in range(n) for f in ("x", "y")], -a_max, a_max)
