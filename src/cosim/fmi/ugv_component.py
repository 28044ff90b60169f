"""Ugv: one mecanum UGV's configuration kinematic model, as an FMU core.

Inputs   ax, ay [m/s2], alpha [rad/s2]: commanded inertial accelerations; hold (Boolean, default false):
         the wheels held (a fault or a brake): the robot stops dead where it is and ignores its commands
Outputs  x, y [m], theta [rad], vx, vy [m/s], omega [rad/s]: the pose and velocity the robot reports;
         wheel_fl/fr/rl/rr [rad/s] (wheel speed references from T_kin); applied_ax/ay/alpha: the
         robot's acceleration; true_x ... true_omega: where it truly is and how it moves
Params   x0, y0 [m], theta0 [rad] (start pose, at rest), a_max, alpha_max, wheel_radius, lx, ly,
         slip: the fraction of the commanded motion lost at the ground, in [0, 1);
         drive: "kinematic" (default, the paper's CKM) or "wheels" (the paper's chain, cosim.wheels);
         wheel.kp, .ki, .motor_gain, .motor_time_constant, .max_voltage, .command_period (drive "wheels")

drive = "kinematic": the commanded accelerations (saturated, direct feedthrough to applied_*) are
integrated exactly; the wheels turn as commanded (wheel_*), the robot moves (1 - slip) times as
far and as fast, and reports that motion, which is also the true one.
drive = "wheels": every wheel.command_period the commanded velocity becomes four wheel-speed
references, which PI loops track through motors with a lag; the robot moves by (1 - slip) times
its wheels' motion (true_*, applied_* its true acceleration), and reports its wheel odometry
(x ... omega), which does not see the slip. Connect the plant to true_* (the shipped scenarios do).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..parameters import UgvParams
from ..ugv import (
    DRIVES,
    HOLD_INPUT,
    TRUE_MOTION_NAMES,
    UGV_FMU_OUTPUTS,
    UGV_FMU_PARAMETERS,
    UGV_INPUT_NAMES,
    UGV_STATE_NAMES,
    WHEEL_NAMES,
    UgvModel,
    ugv_fmu_functions,
)
from ..wheels import WHEEL_FMU_FIELDS, WHEEL_SUBSTEP, WheelParams
from ..parameters import build_parameters
from .component import Component
from .variables import Variable, parameter_variables

_STATE_INFO = {
    "x": ("m", "position, inertial x"),
    "y": ("m", "position, inertial y"),
    "theta": ("rad", "heading about z"),
    "vx": ("m/s", "velocity, inertial x"),
    "vy": ("m/s", "velocity, inertial y"),
    "omega": ("rad/s", "yaw rate"),
}
_INPUT_INFO = {
    "ax": ("m/s2", "commanded acceleration, inertial x"),
    "ay": ("m/s2", "commanded acceleration, inertial y"),
    "alpha": ("rad/s2", "commanded yaw acceleration"),
}


def ugv_variables() -> list[Variable]:
    """Every variable of Ugv.fmu (the names are a contract)."""
    variables = [
        Variable("x0", "parameter", "start position, inertial x", "m", 0.0),
        Variable("y0", "parameter", "start position, inertial y", "m", 0.0),
        Variable("theta0", "parameter", "start heading", "rad", 0.0),
        Variable("slip", "parameter", "fraction of the commanded motion lost at the ground, in [0, 1)", "1", 0.0),
        Variable("drive", "parameter", "robot model: kinematic (the paper's CKM) or wheels (PI wheel loops, motor "
                 "lag, slip, odometry)", None, DRIVES[0], "String"),
    ]
    variables += parameter_variables("", UgvParams())
    variables += parameter_variables("wheel", WheelParams(), WHEEL_FMU_FIELDS)
    for name in UGV_INPUT_NAMES:
        variables.append(Variable(name, "input", *reversed_info(_INPUT_INFO[name]), 0.0))
    variables.append(Variable(HOLD_INPUT, "input", "wheels held: the robot stops dead where it is and ignores its "
                              "commands while true", None, False, "Boolean"))
    for name in UGV_STATE_NAMES:
        variables.append(Variable(name, "output", *reversed_info(_STATE_INFO[name])))
    for name in WHEEL_NAMES:
        variables.append(Variable(name, "output", f"wheel speed reference {name[-2:].upper()}", "rad/s"))
    for name in UGV_INPUT_NAMES:
        unit, text = _INPUT_INFO[name]
        variables.append(Variable(f"applied_{name}", "output", f"{text.replace('commanded', 'the robot')}: the command "
                                  "after saturation (drive kinematic), the wheels' (drive wheels); 0 while held", unit,
                                  depends_on=(name, HOLD_INPUT)))
    for name, true_name in zip(UGV_STATE_NAMES, TRUE_MOTION_NAMES):
        unit, text = _STATE_INFO[name]
        variables.append(Variable(true_name, "output", f"true {text} (drive wheels: not the odometry's)", unit))
    return variables


def reversed_info(info: tuple[str, str]) -> tuple[str, str]:
    """(unit, text) -> (text, unit), the order of Variable's fields."""
    return info[1], info[0]


class UgvComponent(Component):
    """The UGV behind Ugv.fmu: cosim.ugv.ugv_fmu_functions, the same functions the native Ugv.fmu compiles."""

    def __init__(self) -> None:
        super().__init__(ugv_variables())
        self._functions: dict | None = None
        self.model: UgvModel | None = None  # the same kinematics as numbers, for the serial bridge
        self._p = np.zeros(len(UGV_FMU_PARAMETERS))
        self._x = np.zeros(6)  # the state: the commanded motion (drive kinematic), cosim.wheels.WHEELED_STATE (wheels)
        self.drive = DRIVES[0]

    def setup(self) -> None:
        """Validate the parameters and build the model (ParameterError listing every problem)."""
        names = ("a_max", "alpha_max", "wheel_radius", "lx", "ly")
        params, _start, _slip, _wheels, self.drive = build_parameters(
            [
                ("UgvParams", "", lambda: UgvParams(**{n: self.values[n] for n in names})),
                ("pose", "", lambda: _finite_pose(self.values)),
                ("slip", "", self._slip),
                ("WheelParams", "wheel", lambda: WheelParams(**{n: self.values[f"wheel.{n}"] for n in WHEEL_FMU_FIELDS})),
                ("drive", "", self._drive),
            ]
        )
        self._functions = ugv_fmu_functions(params)
        self.model = UgvModel(params)
        self._p = np.array([float(self.values[n]) for n in UGV_FMU_PARAMETERS])
        start = "ugv_wheels_start" if self.drive == "wheels" else "ugv_start"
        self._x = np.asarray(self._functions[start](self._p)).ravel()

    def _command(self) -> np.ndarray:
        return np.array(self.inputs(list(UGV_INPUT_NAMES)))

    def held(self) -> bool:
        """Whether the wheels are held (the input hold)."""
        return bool(self.values[HOLD_INPUT])

    def advance(self, t: float, dt: float) -> None:
        """Advance the model from t over dt [s] (Component.advance): one exact step, or wheel sub-steps; while
        held, the state stopped dead where it is (cosim.ugv.ugv_fmu_functions)."""
        u = self._command()
        if self.held():
            hold = "ugv_wheels_hold" if self.drive == "wheels" else "ugv_hold"
            self._x = np.asarray(self._functions[hold](self._x)).ravel()
            return
        if self.drive != "wheels":
            self._x = np.asarray(self._functions["ugv_step"](self._x, u, dt, self._p)).ravel()
            return
        n = max(1, math.ceil(dt / WHEEL_SUBSTEP - 1e-9))
        x = self._x
        for _ in range(n):
            x = self._functions["ugv_wheels_substep"](x, u, dt / n, self._p)
        self._x = np.asarray(x).ravel()

    def _drive(self) -> str:
        drive = self.values["drive"]
        if drive not in DRIVES:
            raise ParameterError([f"drive = {drive!r}: allowed: {', '.join(DRIVES)}"])
        return str(drive)

    def _slip(self) -> float:
        slip = self.values["slip"]
        if not (isinstance(slip, (int, float)) and 0.0 <= slip < 1.0):
            raise ParameterError([f"slip = {slip!r}: must be a number in [0, 1)"])
        return float(slip)

    def compute_outputs(self) -> dict[str, float]:
        """The outputs at the current time, by FMU variable name."""
        raw = np.nan_to_num([0.0 if self.held() else float(self.values[n]) for n in UGV_INPUT_NAMES])
        outputs = "ugv_wheels_outputs" if self.drive == "wheels" else "ugv_outputs"
        values = np.asarray(self._functions[outputs](self._x, raw, self._p)).ravel()
        return dict(zip(UGV_FMU_OUTPUTS, values.tolist()))

    def initial_outputs(self) -> dict[str, float]:
        """In initialisation mode: at rest at the start pose (x0, y0, theta0)."""
        try:
            x0, y0, theta0 = _finite_pose(self.values)
        except ParameterError:
            return {}
        outputs = {"x": float(x0), "y": float(y0), "theta": float(theta0), "vx": 0.0, "vy": 0.0, "omega": 0.0}
        outputs.update({true: outputs[name] for name, true in zip(UGV_STATE_NAMES, TRUE_MOTION_NAMES)})
        outputs.update({name: 0.0 for name in WHEEL_NAMES})
        return outputs

    def internal_state(self) -> Any:
        """The model's own state, as plain data (for FMU get/set state)."""
        return self._x.tolist()

    def restore_internal(self, internal: Any) -> None:
        """Go back to a state internal_state returned."""
        self._x = np.array(internal)  # the parameters are set again by setup


def _finite_pose(values: dict) -> tuple[float, float, float]:
    pose = []
    problems = []
    for name in ("x0", "y0", "theta0"):
        value = values[name]
        if not (isinstance(value, (int, float)) and np.isfinite(value)):
            problems.append(f"{name} = {value!r}: must be a finite number")
        pose.append(value)
    if problems:
        raise ParameterError(problems)
    return tuple(pose)
