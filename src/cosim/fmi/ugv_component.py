"""Ugv: one mecanum UGV's configuration kinematic model, as an FMU core.

Inputs   ax, ay [m/s2], alpha [rad/s2]: commanded inertial accelerations
Outputs  x, y [m], theta [rad], vx, vy [m/s], omega [rad/s]; wheel_fl/fr/rl/rr [rad/s]
         (wheel speed references from T_kin); applied_ax/ay/alpha: the commands
         after saturation (direct feedthrough of the inputs)
Params   x0, y0 [m], theta0 [rad] (start pose, at rest), a_max, alpha_max, wheel_radius, lx, ly,
         slip: the fraction of the commanded motion lost at the ground, in [0, 1): the wheels turn
         as commanded (wheel_* outputs), the robot moves (1 - slip) times as far and as fast
         (pose, velocity and applied_* outputs, which the plant sees)
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import ParameterError
from ..parameters import UgvParams
from ..ugv import (
    UGV_FMU_OUTPUTS,
    UGV_FMU_PARAMETERS,
    UGV_INPUT_NAMES,
    UGV_STATE_NAMES,
    WHEEL_NAMES,
    UgvModel,
    ugv_fmu_functions,
)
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
    ]
    variables += parameter_variables("", UgvParams())
    for name in UGV_INPUT_NAMES:
        variables.append(Variable(name, "input", *reversed_info(_INPUT_INFO[name]), 0.0))
    for name in UGV_STATE_NAMES:
        variables.append(Variable(name, "output", *reversed_info(_STATE_INFO[name])))
    for name in WHEEL_NAMES:
        variables.append(Variable(name, "output", f"wheel speed reference {name[-2:].upper()}", "rad/s"))
    for name in UGV_INPUT_NAMES:
        unit, text = _INPUT_INFO[name]
        variables.append(Variable(f"applied_{name}", "output", f"{text}, after saturation", unit, depends_on=(name,)))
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
        self._x = np.zeros(6)  # the commanded (wheel) motion

    def setup(self) -> None:
        """Validate the parameters and build the model (ParameterError listing every problem)."""
        names = ("a_max", "alpha_max", "wheel_radius", "lx", "ly")
        params, _start, _slip = build_parameters(
            [
                ("UgvParams", "", lambda: UgvParams(**{n: self.values[n] for n in names})),
                ("pose", "", lambda: _finite_pose(self.values)),
                ("slip", "", self._slip),
            ]
        )
        self._functions = ugv_fmu_functions(params)
        self.model = UgvModel(params)
        self._p = np.array([float(self.values[n]) for n in UGV_FMU_PARAMETERS])
        self._x = np.asarray(self._functions["ugv_start"](self._p)).ravel()

    def _command(self) -> np.ndarray:
        return np.array(self.inputs(list(UGV_INPUT_NAMES)))

    def advance(self, t: float, dt: float) -> None:
        """Advance the model from t over dt [s] (Component.advance)."""
        self._x = np.asarray(self._functions["ugv_step"](self._x, self._command(), dt, self._p)).ravel()

    def _slip(self) -> float:
        slip = self.values["slip"]
        if not (isinstance(slip, (int, float)) and 0.0 <= slip < 1.0):
            raise ParameterError([f"slip = {slip!r}: must be a number in [0, 1)"])
        return float(slip)

    def compute_outputs(self) -> dict[str, float]:
        """The outputs at the current time, by FMU variable name."""
        raw = np.nan_to_num([float(self.values[n]) for n in UGV_INPUT_NAMES])
        values = np.asarray(self._functions["ugv_outputs"](self._x, raw, self._p)).ravel()
        return dict(zip(UGV_FMU_OUTPUTS, values.tolist()))

    def initial_outputs(self) -> dict[str, float]:
        """In initialisation mode: at rest at the start pose (x0, y0, theta0)."""
        try:
            x0, y0, theta0 = _finite_pose(self.values)
        except ParameterError:
            return {}
        outputs = {"x": float(x0), "y": float(y0), "theta": float(theta0), "vx": 0.0, "vy": 0.0, "omega": 0.0}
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
