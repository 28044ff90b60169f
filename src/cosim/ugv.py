"""Mecanum-wheel UGV: configuration kinematic model (paper eq. CKM).

State x_R = [x, y, theta, vx, vy, omega] (inertial position [m], heading [rad],
inertial velocity [m/s], yaw rate [rad/s]); input u = [ax, ay, alpha]
(inertial accelerations [m/s^2], yaw acceleration [rad/s^2]), each clipped to
its limit: dx_R/dt = [vx, vy, omega, sat(ax), sat(ay), sat(alpha)].

Body-frame velocity and wheel speeds: cosim.mecanum (the kinematics the wheel chain shares).
"""

from __future__ import annotations

import casadi as ca

from .mecanum import body_rotation, forward_matrix_expression, wheel_matrix_expression
from .parameters import UgvParams
from .robot_layout import APPLIED_PREFIX, COMMAND, MOTION, TRUE_PREFIX
from .symbolic import symbolic_copy
from .wheels import WHEEL_FMU_FIELDS, WheelParams, held_wheels, wheeled_robot_expressions

UGV_STATE_NAMES: tuple[str, ...] = MOTION
UGV_INPUT_NAMES: tuple[str, ...] = COMMAND
#: Ugv.fmu's Boolean input that holds the wheels (a fault, or a brake): while true the robot stands where it is.
HOLD_INPUT = "hold"
WHEEL_NAMES: tuple[str, ...] = ("wheel_fl", "wheel_fr", "wheel_rl", "wheel_rr")


class UgvModel:
    """Compiled CKM of one UGV.

    Functions (casadi, numeric or symbolic):
        saturate(u) -> u clipped to [-a_max, a_max]^2 x [-alpha_max, alpha_max]
        rhs(x, u) -> dx/dt
        step(x, u, dt) -> x after dt with u held constant (exact for the double integrator)
        wheel_speeds(x) -> [w_FL, w_FR, w_RL, w_RR] [rad/s]
        odometry(theta, wheels) -> inertial [vx, vy, omega] from wheel speeds
    """

    def __init__(self, params: UgvParams, parameters: ca.SX | None = None):
        """``parameters``: the symbols ``params`` holds, for Functions that take them as a last input p."""
        self.params = params
        extra, names = ([], []) if parameters is None else ([parameters], ["p"])
        x = ca.SX.sym("x", 6)
        u = ca.SX.sym("u", 3)
        dt = ca.SX.sym("dt")
        limits = ca.vertcat(params.a_max, params.a_max, params.alpha_max)
        u_sat = ca.fmin(ca.fmax(u, -limits), limits)
        self.saturate = ca.Function("ugv_saturate", [u, *extra], [u_sat], ["u", *names], ["u_sat"])
        self.rhs = ca.Function("ugv_rhs", [x, u, *extra], [ca.vertcat(x[3:6], u_sat)], ["x", "u", *names], ["xdot"])
        position = x[0:3] + x[3:6] * dt + 0.5 * u_sat * dt**2
        self.step = ca.Function("ugv_step", [x, u, dt, *extra], [ca.vertcat(position, x[3:6] + u_sat * dt)],
                                ["x", "u", "dt", *names], ["x_next"])
        body = body_rotation(x[2]) @ x[3:5]
        wheels = wheel_matrix_expression(params) @ ca.vertcat(body, x[5])
        self.wheel_speeds = ca.Function("ugv_wheel_speeds", [x, *extra], [wheels], ["x", *names], ["wheels"])
        theta = ca.SX.sym("theta")
        w = ca.SX.sym("w", 4)
        v_body = forward_matrix_expression(params) @ w
        v_inertial = body_rotation(theta).T @ v_body[0:2]
        self.odometry = ca.Function("ugv_odometry", [theta, w, *extra], [ca.vertcat(v_inertial, v_body[2])],
                                    ["theta", "wheels", *names], ["v"])


#: The parameters of Ugv.fmu, in the order of the generated functions' input ``p``.
UGV_FMU_PARAMETERS: tuple[str, ...] = ("x0", "y0", "theta0", "slip", "a_max", "alpha_max", "wheel_radius", "lx", "ly",
                                       *(f"wheel.{n}" for n in WHEEL_FMU_FIELDS))
#: Where the robot truly is and how it moves (drive = "wheels": not where its odometry says), in output order.
TRUE_MOTION_NAMES: tuple[str, ...] = tuple(f"{TRUE_PREFIX}{n}" for n in UGV_STATE_NAMES)
#: The outputs of Ugv.fmu, in the order of ``ugv_outputs`` and ``ugv_wheels_outputs``.
UGV_FMU_OUTPUTS: tuple[str, ...] = (*UGV_STATE_NAMES, *WHEEL_NAMES, *(f"{APPLIED_PREFIX}{n}" for n in UGV_INPUT_NAMES),
                                    *TRUE_MOTION_NAMES)
#: Ugv.fmu's ``drive`` models: the paper's CKM, or the paper's chain down to the wheels (cosim.wheels).
DRIVES: tuple[str, ...] = ("kinematic", "wheels")


def ugv_fmu_functions(params: UgvParams | None = None) -> dict[str, ca.Function]:
    """What Ugv.fmu computes, as Functions of its state, the command u (3) and p (UGV_FMU_PARAMETERS).

    drive = "kinematic", state s = the commanded motion (6):
    ugv_start(p) -> s0: at rest at the start pose (x0, y0, theta0);
    ugv_step(s, u, dt, p) -> s after dt (UgvModel.step: the double integrator, u saturated);
    ugv_outputs(s, u, p) -> UGV_FMU_OUTPUTS: the ground motion (1 - slip) times the commanded
    motion about the start pose (also as the true motion), the wheel speed references of the
    commanded motion, and the applied (saturated, slipped) accelerations.
    drive = "wheels", state z = cosim.wheels.WHEELED_STATE: ugv_wheels_start(p) -> z0,
    ugv_wheels_substep(z, u, h, p) -> z after a sub-step h <= WHEEL_SUBSTEP, ugv_wheels_outputs(z, u, p)
    (cosim.wheels.wheeled_robot_expressions).
    Wheels held (HOLD_INPUT): ugv_hold(s) and ugv_wheels_hold(z) are the state stopped dead where it is
    (every velocity, wheel speed, PI integral and reference zero, the poses kept); while held the
    state stays there and the outputs are those of a zero command. With ``params`` the UGV geometry is those numbers (pose,
    slip and wheel.* stay in p); without, every entry of p is a symbol.
    """
    pose_slip = [ca.SX.sym(name) for name in UGV_FMU_PARAMETERS[:4]]
    geometry = ("a_max", "alpha_max", "wheel_radius", "lx", "ly")
    symbols: list[ca.SX] = []
    symbolic = symbolic_copy(UgvParams(), geometry, "", symbols)
    wheel_symbols: list[ca.SX] = []
    wheels = symbolic_copy(WheelParams(), WHEEL_FMU_FIELDS, "wheel", wheel_symbols)
    p = ca.vertcat(*pose_slip, *symbols, *wheel_symbols)
    if params is None:
        ugv, model, extra = symbolic, UgvModel(symbolic, ca.vertcat(*symbols)), [ca.vertcat(*symbols)]
    else:
        ugv, model, extra = params, UgvModel(params), []
    x0, y0, theta0, slip = pose_slip
    s, u, dt = ca.SX.sym("s", 6), ca.SX.sym("u", 3), ca.SX.sym("dt")
    start = ca.vertcat(x0, y0, theta0)
    ground = 1.0 - slip
    motion = ca.vertcat(start + ground * (s[0:3] - start), ground * s[3:6])
    outputs = ca.vertcat(motion, model.wheel_speeds(s, *extra), ground * model.saturate(u, *extra), motion)
    z0, (z, zu, h, substep), (zo, zou, wheeled_outputs) = wheeled_robot_expressions(model, ugv, wheels, slip, start,
                                                                                    extra)
    return {
        "ugv_start": ca.Function("ugv_start", [p], [ca.vertcat(start, 0.0, 0.0, 0.0)], ["p"], ["s0"]),
        "ugv_step": ca.Function("ugv_step", [s, u, dt, p], [model.step(s, u, dt, *extra)], ["s", "u", "dt", "p"],
                                ["s_next"]),
        "ugv_outputs": ca.Function("ugv_outputs", [s, u, p], [outputs], ["s", "u", "p"], ["y"]),
        "ugv_wheels_start": ca.Function("ugv_wheels_start", [p], [z0], ["p"], ["z0"]),
        "ugv_wheels_substep": ca.Function("ugv_wheels_substep", [z, zu, h, p], [substep], ["z", "u", "h", "p"],
                                          ["z_next"]),
        "ugv_wheels_outputs": ca.Function("ugv_wheels_outputs", [zo, zou, p], [wheeled_outputs], ["z", "u", "p"], ["y"]),
        "ugv_hold": ca.Function("ugv_hold", [s], [ca.vertcat(s[0:3], ca.DM.zeros(3))], ["s"], ["s_held"]),
        "ugv_wheels_hold": ca.Function("ugv_wheels_hold", [z], [held_wheels(z)], ["z"], ["z_held"]),
        **bridge_functions(model, extra, s, u, dt, p),
    }


def bridge_functions(model: UgvModel, extra: list, s: ca.SX, u: ca.SX, dt: ca.SX, p: ca.SX) -> dict[str, ca.Function]:
    """What UgvSerialBridge.fmu computes about the robot it talks to, as Functions of p (UGV_FMU_PARAMETERS):

    ugv_saturate(u, p) -> the command within the robot's limits;
    ugv_wheel_speeds(s, p) -> the four wheel-speed references [rad/s] of the motion s (T_kin R_0i(theta));
    ugv_odometry_step(s, w, dt, p) -> s after dt with the measured wheel speeds w [rad/s]: the velocity from the
    forward kinematics, the pose integrated with the trapezoidal rule, x' = x + (v + v') dt / 2.
    """
    w = ca.SX.sym("w", 4)
    velocity = model.odometry(s[2], w, *extra)
    stepped = ca.vertcat(s[0:3] + 0.5 * (s[3:6] + velocity) * dt, velocity)
    return {
        "ugv_saturate": ca.Function("ugv_saturate", [u, p], [model.saturate(u, *extra)], ["u", "p"], ["u_sat"]),
        "ugv_wheel_speeds": ca.Function("ugv_wheel_speeds", [s, p], [model.wheel_speeds(s, *extra)], ["s", "p"],
                                        ["wheels"]),
        "ugv_odometry_step": ca.Function("ugv_odometry_step", [s, w, dt, p], [stepped], ["s", "w", "dt", "p"],
                                         ["s_next"]),
    }
