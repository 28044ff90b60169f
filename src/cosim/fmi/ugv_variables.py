"""Ugv.fmu's variables: one mecanum UGV, the paper's configuration kinematic model or its wheels (fmus/native/c/ugv.c).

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

from ..parameters import Bounds, UgvParams
from ..ugv import DRIVES, HOLD_INPUT, TRUE_MOTION_NAMES, UGV_INPUT_NAMES, UGV_STATE_NAMES, WHEEL_NAMES
from ..wheels import WHEEL_FMU_FIELDS, WheelParams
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
        Variable("slip", "parameter", "fraction of the commanded motion lost at the ground, in [0, 1)", "1", 0.0,
                 bounds=Bounds(0.0, 1.0, high_open=True)),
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
