"""Controller behind Mpc.fmu: computes the n UGVs' accelerations (n = 3, or the build's --robots).

Inputs   balloon.x/y/z [m], balloon.phi/theta/psi [rad] and their rates, payload.x/y/z [m],
         payload.vx/vy/vz [m/s], payload.phi/theta [rad], payload.dphi/dtheta [rad/s];
         ugv{i}.x/y [m], ugv{i}.theta [rad], ugv{i}.vx/vy [m/s], ugv{i}.omega [rad/s]
         (names match the BalloonPlant and Ugv outputs); ground.normal_force [N] (the payload's string is
         slack while the ground carries more than half its weight); wind.vx/vy/vz [m/s], the measured
         wind the prediction assumes over the horizon (default 0: calm air; Wind.fmu's outputs)
Outputs  ugv{i}.ax/ay [m/s2], ugv{i}.alpha [rad/s2]; ref.x/y/z [m]; solve_time [s]; status;
         estimate.balloon.fx/fy/fz [N], .tx/ty/tz [N.m], estimate.payload.fx/fy/fz [N]: the offset-free MPC's disturbance
         estimate (cosim.mpc.disturbance; 0 for kinds without one)
Params   controller.kind: a kind of cosim.controllers.registry ('ltv' or 'nmpc': cosim.mpc; 'baseline':
         a PD law, not an MPC); reference.waypoints (rows 't x y z', held
         between rows); timing.compute_time, timing.compute_budget: when a command takes
         effect (cosim.controllers.timing: at once, after the measured solve time, or a budget);
         the prediction model's env.*, balloon.*, payload.*, tether.* (they must describe the
         plant); mpc.* settings; baseline.* gains

The controller samples every mpc.sample_time T_s (the first doStep, then the doStep
starting T_s later) and holds its outputs in between; its communication step h
must divide T_s. The command computed in doStep(t, h) reaches the robots at
t + h, when a Jacobi master publishes the step's outputs: that latency tau = h is
what the MPC models (the previous command applies during [t, t + h]). With h = T_s
(the paper's grid) the command waits a whole sample; with the base step of the
paper's robots (0.05 s) it waits 50 ms, as on robots whose controller computes in
milliseconds. With timing.compute_time 'measured' or 'budget' it waits for its computation too, n
steps (cosim.controllers.timing), and the law models that delay (the last sample's, at most T_s).
Status (cosim.controller_status): 0 ok, 1 fallback to the previous plan, 2 stopping the UGVs, 3 ok
with a robot that stopped following its commands planned standing still, 4 the tension bounds soft (no
plan kept them), 5 late (the solve overran its sample); each change is warned of once.
"""

from __future__ import annotations

import shutil
import time
from pathlib import Path
from dataclasses import fields, replace
from typing import Any

import numpy as np

from ..controllers.baseline import BaselineGains
from ..controllers.law import UGV_FIELDS, ControlLaw, ControllerSetup, Measurement
from ..controllers.mpc_law import mpc_setting_names, mpc_settings
from ..controllers.registry import CONTROLLERS, build_controller, check_controllers
from ..controller_status import ControllerStatus, status_legend
from ..controllers.timing import STEP_TOLERANCE, ComputeTiming
from ..mpc.codegen import cache_dir, compile_into
from ..mpc.controller import MpcController, MpcSettings
from ..mpc.numerics import MPC_NUMERICS
from ..mpc.prediction import DISTURBANCE_FIELDS
from ..mpc.reach import reach_problems
from ..errors import CosimError, ParameterError
from ..parameters import (ENV_FIELDS, EARTH_LAB, N_UGV, BalloonParams, PayloadParams, PlantParams, TetherParams,
                          UgvParams, build_parameters, check_robot_count)
from ..plant import WIND_NAMES
from ..robot_layout import COMMAND, COMMAND_MEANING, UNITS, robot_name, robot_variables
from ..presets import SHARED_GROUPS
from ..reference import PAPER_WAYPOINTS, WaypointTable
from .component import Component, StepError
from .variables import Variable, parameter_variables

#: What the controller commands each robot, in the order of a Command.accelerations row.
UGV_COMMANDS: tuple[str, ...] = COMMAND
BALLOON_INPUTS = {
    "balloon.x": "m", "balloon.y": "m", "balloon.z": "m",
    "balloon.phi": "rad", "balloon.theta": "rad", "balloon.psi": "rad",
    "balloon.vx": "m/s", "balloon.vy": "m/s", "balloon.vz": "m/s",
    "balloon.dphi": "rad/s", "balloon.dtheta": "rad/s", "balloon.dpsi": "rad/s",
}
PAYLOAD_INPUTS = {
    "payload.x": "m", "payload.y": "m", "payload.z": "m",
    "payload.vx": "m/s", "payload.vy": "m/s", "payload.vz": "m/s",
    "payload.phi": "rad", "payload.theta": "rad",
    "payload.dphi": "rad/s", "payload.dtheta": "rad/s",
}
#: The ground's measured normal force on the payload (BalloonPlant.fmu's output of that name).
GROUND_FORCE = "ground.normal_force"
UGV_INPUTS = {name: UNITS[name] for name in UGV_FIELDS}
#: The shared payload and tether fields (cosim.presets.SHARED_GROUPS).
MODEL_FIELDS = {prefix: names for prefix, _attribute, names in SHARED_GROUPS if prefix in ("payload", "tether")}


def model_parameter_variables(params: PlantParams) -> list[Variable]:
    """The prediction model's parameters (env.*, balloon.*, payload.*, tether.*), start values from ``params``.

    They carry the plant's names (cosim.presets.SHARED_GROUPS): a scenario binds one shared value to both.
    """
    return [v for prefix, attribute, names in SHARED_GROUPS
            for v in parameter_variables(prefix, getattr(params, attribute), names)]


def controller_variables(robots: int = N_UGV) -> list[Variable]:
    """Every variable of Mpc.fmu for ``robots`` robots (the names are a contract)."""
    variables = [
        Variable("controller.kind", "parameter", "control law: " + ", ".join(CONTROLLERS), None, "ltv", "String"),
        Variable("reference.waypoints", "parameter", "payload reference rows 't x y z' [s, m], held between rows", None,
                 PAPER_WAYPOINTS, "String"),
    ]
    variables += parameter_variables("timing", ComputeTiming())
    variables += parameter_variables("baseline", BaselineGains())
    variables += parameter_variables("mpc", MpcSettings(), tuple(mpc_setting_names()))
    variables += model_parameter_variables(PlantParams())
    variables += parameter_variables("", UgvParams(), ("a_max",))
    for name, unit in BALLOON_INPUTS.items():
        variables.append(Variable(name, "input", f"measured {name}", unit, 0.0))
    for name, unit in PAYLOAD_INPUTS.items():
        variables.append(Variable(name, "input", f"measured {name}", unit, 0.0))
    for i in range(1, robots + 1):
        for field_name, unit in UGV_INPUTS.items():
            variables.append(Variable(f"{robot_name(i)}.{field_name}", "input", f"measured UGV {i} {field_name}", unit, 0.0))
    variables.append(Variable(GROUND_FORCE, "input", "measured normal force of the ground on the payload (0: not "
                              "measured, the payload hangs; more than half its weight: its string is slack)", "N", 0.0))
    for name, axis in zip(WIND_NAMES, "xyz"):
        variables.append(Variable(name, "input", f"measured wind, inertial {axis} (held over the horizon)", "m/s", 0.0))
    variables += [Variable(f"{robot_name(i)}.{name}", "output", f"UGV {i} commanded {COMMAND_MEANING[name]}", UNITS[name])
                  for i in range(1, robots + 1) for name in COMMAND]
    variables += [
        Variable("ref.x", "output", "payload reference now, inertial x", "m"),
        Variable("ref.y", "output", "payload reference now, inertial y", "m"),
        Variable("ref.z", "output", "payload reference now, height", "m"),
        Variable("solve_time", "output", "wall time of the last controller computation", "s"),
        Variable("status", "output", status_legend(), None, type="Integer"),
    ]
    for name in DISTURBANCE_FIELDS:
        body, axis = name.split(".")
        what = (f"torque on the {body}, body {axis[-1]}", "N.m") if axis.startswith("t") else \
            (f"force on the {body}, inertial {axis[-1]}", "N")
        variables.append(Variable(f"estimate.{name}", "output", f"estimated disturbance {what[0]}", what[1]))
    return variables


#: Where Mpc.fmu carries its MPC's model code, compiled at the build (a folder in its resources).
COMPILED_FOLDER = "compiled"


def compile_model_code(robots: int, folder: Path) -> list[Path]:
    """Compile the model functions of Mpc.fmu's MPC kinds (cosim.mpc.controller.MpcController.model_functions)
    for ``robots`` robots and the default mpc.* settings, and the MPC's numerics (cosim.mpc.numerics), into
    ``folder``; their paths. The functions take the
    physical parameters as an input, so the libraries serve any parameter values; another mpc.substeps (or
    another CasADi at run time) compiles on first use, into the cache (cosim.mpc.codegen). CosimError if the
    compiler fails."""
    component = ControllerComponent(robots)
    settings = replace(mpc_settings(component.values, "ltv"), code_generation=False)
    controller = MpcController(component.model_params(), UgvParams(a_max=component.values["a_max"]), settings)
    folder.mkdir(parents=True, exist_ok=True)
    libraries = []
    for function in controller.model_functions():
        cached, _built, reason = compile_into(function, cache_dir())  # a later build of the same code compiles nothing
        if reason:
            raise CosimError(f"Mpc.fmu's model code ({function.name()}) could not be compiled: {reason}")
        libraries.append(Path(shutil.copy2(cached, folder / cached.name)))
    numerics, reason = MPC_NUMERICS.compile_into(folder)  # the MPC's building blocks in C (cosim.mpc.numerics)
    if reason:
        raise CosimError(f"Mpc.fmu's numerics ({numerics.name}) could not be compiled: {reason}")
    return [*libraries, numerics]


class ControllerComponent(Component):
    """Mpc.fmu's core: reads measurements, runs the controller kind chosen, writes held UGV accelerations."""

    def __init__(self, robots: int = N_UGV, compiled_folders: tuple[Path, ...] = ()) -> None:
        self.robots = check_robot_count(robots)
        self.compiled_folders = compiled_folders  # the model code compiled at the build (Mpc.fmu's resources)
        super().__init__(controller_variables(robots))
        self._command = np.zeros((robots, 3))
        self._reference = np.zeros(3)
        self._solve_time = 0.0
        self._status = ControllerStatus.OK
        self._estimates: dict[str, float] = {}
        self._next_sample: float | None = None  # [s]: when the controller samples next (None: at the next doStep)
        self._latency: float | None = None  # [s]: the communication step, told to the law at the first sample
        self._last_warning: tuple | None = None  # the (status, message) last warned of: each is warned of once in a row
        self._pending: dict | None = None  # a command waiting for its computation time (cosim.controllers.timing)
        self._last_steps = 1  # communication steps the last sample's computation took
        self._told_latency: float | None = None  # [s]: the delay the law models now
        self.law: ControlLaw | None = None

    def setup(self) -> None:
        """Build the waypoints and the controller of ``controller.kind`` (every problem at once)."""
        v = self.values
        setup = ControllerSetup(values=dict(v), model=self.model_params, ugv=UgvParams(a_max=v["a_max"]),
                                sample_time=v["mpc.sample_time"], compiled_folders=self.compiled_folders)
        self.waypoints, self.timing, _, self.law = build_parameters([
            ("reference", "reference", lambda: WaypointTable.parse(str(v["reference.waypoints"]))),
            ("ComputeTiming", "timing", lambda: ComputeTiming(v["timing.compute_time"], v["timing.compute_budget"])),
            ("controllers", "", lambda: check_controllers(v)),
            ("controller", "controller", lambda: build_controller(v["controller.kind"], setup)),
        ])
        self.kind = str(v["controller.kind"])
        self.warnings += self.law.notes
        self._reference = self.waypoints.at(self.time)
        self._check_reach(setup)

    def _check_reach(self, setup: ControllerSetup) -> None:
        """Refuse waypoints the tethers or the workspace cannot reach (ParameterError), warn of marginal ones
        (cosim.mpc.reach; the MPC's model geometry and bounds)."""
        v = self.values
        box = (v["mpc.max_payload_horizontal"], v["mpc.payload_min_z"], v["mpc.payload_max_z"])
        refusals, warnings = reach_problems(setup.model(), self.waypoints, v["mpc.max_ugv_position"], box)
        self.warnings += warnings
        if refusals:
            raise ParameterError(refusals)

    def model_params(self) -> PlantParams:
        """The prediction model's PlantParams from the env.*, balloon.*, payload.*, tether.* values (ParameterError)."""
        v = self.values
        env, balloon, payload, tethers = build_parameters(
            [
                ("Environment", "env", lambda: replace(EARTH_LAB, name="mpc-model", **{n: v[f"env.{n}"] for n in ENV_FIELDS})),
                ("BalloonParams", "balloon",
                 lambda: BalloonParams(**{f.name: v[f"balloon.{f.name}"] for f in fields(BalloonParams)})),
                ("PayloadParams", "payload", lambda: PayloadParams(**{n: v[f"payload.{n}"] for n in MODEL_FIELDS["payload"]})),
                ("TetherParams", "tether",
                 lambda: TetherParams(model="rigid", count=self.robots,
                                      **{n: v[f"tether.{n}"] for n in MODEL_FIELDS["tether"]})),
            ]
        )
        (params,) = build_parameters([("BalloonParams", "balloon", lambda: PlantParams(env, balloon, payload, tethers))])
        return params

    def measurement(self) -> Measurement:
        """The measured inputs, by name."""
        def read(*names: str) -> np.ndarray:
            return np.array(self.inputs(list(names)), dtype=float)

        ugv = robot_variables(self.robots, UGV_FIELDS)
        return Measurement(
            balloon_position=read("balloon.x", "balloon.y", "balloon.z"),
            balloon_attitude=read("balloon.phi", "balloon.theta", "balloon.psi"),
            balloon_velocity=read("balloon.vx", "balloon.vy", "balloon.vz"),
            balloon_rates=read("balloon.dphi", "balloon.dtheta", "balloon.dpsi"),
            payload_position=read("payload.x", "payload.y", "payload.z"),
            payload_velocity=read("payload.vx", "payload.vy", "payload.vz"),
            swing=read("payload.phi", "payload.theta"),
            swing_rates=read("payload.dphi", "payload.dtheta"),
            ugv=read(*ugv).reshape(self.robots, len(UGV_FIELDS)),
            wind=read(*WIND_NAMES),
            ground_force=float(read(GROUND_FORCE)[0]),
        )

    def advance(self, t: float, dt: float) -> None:
        """A controller sample at t if one is due (the module docstring), else hold the outputs; a command
        computed earlier takes effect at the end of this step if its computation time has passed by then."""
        sample_time = float(self.values["mpc.sample_time"])
        self._check_step(t, dt, sample_time)
        self._reference = self.waypoints.at(t)
        if self._pending is not None and t + dt >= self._pending["at"] - STEP_TOLERANCE * dt:
            self._publish(**{k: v for k, v in self._pending.items() if k != "at"})
            self._pending = None
        if self._next_sample is not None and t < self._next_sample - STEP_TOLERANCE * sample_time:
            return
        if self._latency is None:
            self._latency = dt
        self._next_sample = t + sample_time
        if self._pending is not None:  # still computing the previous sample's command: this sample is skipped
            return
        self._model_latency(dt, sample_time)
        started = time.perf_counter()
        preview = self.waypoints.at(t + dt + sample_time * np.arange(self.law.horizon))
        command = self.law.sample(t, self.measurement(), np.atleast_2d(preview))
        self._solve_time = time.perf_counter() - started
        steps = self.timing.steps(self._solve_time, dt)
        self._last_steps = steps
        status, message = command.status, command.message
        if steps * dt > sample_time * (1.0 + STEP_TOLERANCE):
            status = ControllerStatus.LATE
            message = (f"the command took effect {steps * dt:.6g} s after its measurement, after the next sample "
                       f"was due (solve {self.timing.delay(self._solve_time):.3g} s, timing.compute_time = "
                       f"{self.timing.compute_time!r}); its own status {int(command.status)}: {command.message}")
        taken = {"accelerations": command.accelerations, "status": status, "message": message,
                 "estimates": dict(command.estimates), "t": t}
        if steps == 1:
            self._publish(**taken)
        else:
            self._pending = {**taken, "at": t + steps * dt}

    def _model_latency(self, dt: float, sample_time: float) -> None:
        """Tell the law the delay [s] from this measurement to its command, if it changed: the steps the
        computation takes (its budget, or the last sample's measured time), at most one sample."""
        steps = self.timing.steps(self.timing.compute_budget, dt) if self.timing.compute_time == "budget" \
            else self._last_steps
        latency = min(steps * dt, sample_time)
        if latency != self._told_latency:
            self.law.set_latency(latency)
            self._told_latency = latency

    def _publish(self, accelerations: np.ndarray, status: ControllerStatus, message: str, estimates: dict,
                 t: float) -> None:
        """Make a sample's command (computed from the measurement at ``t`` [s]) the outputs; warn of a status
        other than ok once per change."""
        self._command, self._status, self._estimates = np.asarray(accelerations), ControllerStatus(status), estimates
        if status != ControllerStatus.OK and (status, message) != self._last_warning:
            self.warnings.append(f"t = {t:.6g} s: controller status {int(status)}: {message}")
        self._last_warning = None if status == ControllerStatus.OK else (status, message)

    def _check_step(self, t: float, dt: float, sample_time: float) -> None:
        """StepError for a communication step that does not divide the sample time, or differs from the first."""
        ratio = sample_time / dt
        if ratio < 1.0 - STEP_TOLERANCE or abs(ratio - round(ratio)) > STEP_TOLERANCE * ratio:
            raise StepError(f"communication step {dt:g} s at t = {t:.6g} s: must divide mpc.sample_time = "
                            f"{sample_time:g} s (the controller samples every mpc.sample_time)")
        if self._latency is not None and abs(dt - self._latency) > STEP_TOLERANCE * self._latency:
            raise StepError(f"communication step {dt:g} s at t = {t:.6g} s: the controller models the latency of "
                            f"its first step, {self._latency:g} s; keep the communication step fixed")

    def compute_outputs(self) -> dict[str, Any]:
        """Accelerations per robot, the reference now, the solve time and the status."""
        outputs: dict[str, Any] = {}
        for i in range(self.robots):
            for k, name in enumerate(UGV_COMMANDS):
                outputs[f"{robot_name(i + 1)}.{name}"] = float(self._command[i, k])
        outputs.update({"ref.x": self._reference[0], "ref.y": self._reference[1], "ref.z": self._reference[2]})
        outputs.update({"solve_time": self._solve_time, "status": int(self._status)})
        outputs.update({f"estimate.{n}": self._estimates.get(n, 0.0) for n in DISTURBANCE_FIELDS})
        return {k: (v if isinstance(v, int) else float(v)) for k, v in outputs.items()}

    def internal_state(self) -> Any:
        """The controller's memory and the held outputs."""
        return {
            "law": None if self.law is None else self.law.memory(),
            "command": self._command.tolist(),
            "reference": list(map(float, self._reference)),
            "solve_time": self._solve_time,
            "status": int(self._status),
            "estimates": self._estimates,
            "next_sample": self._next_sample,
            "latency": self._latency,
            "last_steps": self._last_steps,
            "told_latency": self._told_latency,
            "pending": None if self._pending is None else {**self._pending,
                                                           "accelerations": np.asarray(self._pending["accelerations"]).tolist(),
                                                           "status": int(self._pending["status"])},
        }

    def restore_internal(self, internal: Any) -> None:
        """Back to a state internal_state gave (the law's modelled delay first: restoring the law's memory
        after it keeps what that memory holds of the delay's discretisation)."""
        if self.law is not None:
            if internal["told_latency"] is not None:
                self.law.set_latency(internal["told_latency"])
            self.law.restore(internal["law"])
        self._command = np.array(internal["command"])
        self._reference = np.array(internal["reference"])
        self._solve_time = internal["solve_time"]
        self._status = ControllerStatus(internal["status"])
        self._estimates = dict(internal["estimates"])
        self._next_sample, self._latency = internal["next_sample"], internal["latency"]
        self._pending = None if internal.get("pending") is None else dict(internal["pending"])
        self._last_steps, self._told_latency = internal["last_steps"], internal["told_latency"]


