"""The wheel level below the CKM: four PI wheel-speed loops driving motors with a first-order lag.

Per wheel, with reference w_ref [rad/s], speed w [rad/s] and encoder angle q [rad]:

    e = w_ref - w,   V = k_p e + k_i int(e) dt  (clipped to +-V_max, anti-windup by clamping)
    tau dw/dt = K V - w          (motor with time constant tau [s], gain K [rad/s per V])
    dq/dt = w,   counts = floor(q * N / (2 pi))   (encoder with N counts per revolution)

The robot's ground velocity is (1 - slip) times the forward kinematics of the
wheel speeds (slip in [0, 1)); ``watchdog_timeout`` is how long the robot runs
on its last command before it stops its wheels (default 250 ms).

The same loops, in CasADi (``wheel_loop_step``), run in the robot emulator and in
Ugv.fmu with ``drive = "wheels"`` (``wheeled_robot_expressions``: the paper's chain of
acceleration commands, wheel-speed references every ``command_period``, the loops,
slip, and odometry as the reported pose).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .mecanum import body_rotation, forward_matrix, forward_matrix_expression, wheel_matrix_expression
from .parameters import NON_NEGATIVE, POSITIVE, Bounds, UgvParams, bound_problems, quantity, raise_if_problems


@dataclass(frozen=True)
class WheelParams:
    """One wheel drive: PI speed loop, motor lag, voltage limit, encoder resolution."""
    kp: float = quantity(5.0, "1", "proportional gain of the wheel-speed loop [V per rad/s]", POSITIVE)
    ki: float = quantity(100.0, "1/s", "integral gain of the wheel-speed loop [V per rad]", NON_NEGATIVE)
    motor_gain: float = quantity(1.0, "1", "motor steady-state speed per volt [rad/s per V]", POSITIVE)
    motor_time_constant: float = quantity(0.05, "s", "motor time constant tau", POSITIVE)
    max_voltage: float = quantity(24.0, "1", "supply limit of the loop output [V]", POSITIVE)
    counts_per_revolution: int = quantity(1024, "1", "encoder counts per wheel revolution", POSITIVE)
    slip: float = quantity(0.0, "1", "fraction of wheel speed lost to slip at the ground", Bounds(0.0, 1.0, high_open=True))
    watchdog_timeout: float = quantity(0.25, "s", "time without a valid command before the wheels stop", POSITIVE)
    command_period: float = quantity(0.05, "s", "period of the wheel-speed references (the paper's robots: ~20 Hz)",
                                     POSITIVE)

    def __post_init__(self) -> None:
        problems = bound_problems(self)
        raise_if_problems(problems)


@dataclass
class WheelDrive:
    """State and integration of the four wheel loops (``wheel_loop_step`` on sub-steps of at most WHEEL_SUBSTEP)."""

    params: WheelParams = field(default_factory=WheelParams)
    speeds: np.ndarray = field(default_factory=lambda: np.zeros(4))
    integrals: np.ndarray = field(default_factory=lambda: np.zeros(4))
    angles: np.ndarray = field(default_factory=lambda: np.zeros(4))

    def __post_init__(self) -> None:
        w, i, r, h = ca.SX.sym("w", 4), ca.SX.sym("i", 4), ca.SX.sym("r", 4), ca.SX.sym("h")
        speeds, integrals = wheel_loop_step(self.params, w, i, r, h)
        self._substep = ca.Function("wheel_substep", [w, i, r, h], [speeds, integrals])

    def step(self, references: np.ndarray, dt: float) -> None:
        """Track the wheel speed ``references`` [rad/s] over ``dt`` [s]; the encoders integrate the speeds."""
        n = max(1, math.ceil(dt / WHEEL_SUBSTEP - 1e-9))
        h = dt / n
        references = np.asarray(references, dtype=float)
        for _ in range(n):
            speeds, integrals = self._substep(self.speeds, self.integrals, references, h)
            self.speeds, self.integrals = np.asarray(speeds).ravel(), np.asarray(integrals).ravel()
            self.angles = self.angles + h * self.speeds

    def encoder_counts(self) -> np.ndarray:
        """Encoder counts of the four wheels (from their angles)."""
        return np.floor(self.angles * self.params.counts_per_revolution / (2 * math.pi)).astype(int)

    def stop(self) -> None:
        """Watchdog action: references to zero and the integrators cleared."""
        self.integrals[:] = 0.0


@dataclass
class GroundRobot:
    """A mecanum robot on the ground: the wheel loops, and the true pose they move it to.

    Body velocity = (1 - slip) F w (F the forward kinematics of cosim.ugv, w the wheel
    speeds), rotated into the world by the heading and integrated: x, y [m], theta [rad].
    The encoders (``drive.encoder_counts``) see the wheels, not the ground.
    """

    ugv: UgvParams = field(default_factory=UgvParams)
    wheels: WheelParams = field(default_factory=WheelParams)
    pose: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        self.drive = WheelDrive(self.wheels)
        self.pose = np.array(self.pose, dtype=float)
        self.velocity = np.zeros(2)  # true ground velocity in the world [m/s]
        self._forward = forward_matrix(self.ugv)

    def step(self, references: np.ndarray, dt: float) -> None:
        """Run the wheel loops on ``references`` [rad/s] for dt [s] and move on the ground."""
        self.drive.step(references, dt)
        vx, vy, wz = (1.0 - self.wheels.slip) * (self._forward @ self.drive.speeds)
        c, s = np.cos(self.pose[2]), np.sin(self.pose[2])
        self.velocity = np.array([c * vx - s * vy, s * vx + c * vy])
        self.pose = self.pose + dt * np.array([self.velocity[0], self.velocity[1], wz])


#: The wheel parameters Ugv.fmu takes as wheel.* (its generated functions' p, after cosim.ugv.UGV_FMU_PARAMETERS).
WHEEL_FMU_FIELDS: tuple[str, ...] = ("kp", "ki", "motor_gain", "motor_time_constant", "max_voltage", "command_period")
#: Longest explicit-Euler sub-step of the wheel loops [s] (the motor time constant is 50 ms).
WHEEL_SUBSTEP = 1e-3
#: The state of a wheeled robot (Ugv.fmu with drive = "wheels"), by part, in order, with sizes.
WHEELED_STATE: tuple[tuple[str, int], ...] = (
    ("commanded", 6),  # the commanded motion [x, y, theta, vx, vy, omega]: the integrated acceleration commands
    ("speeds", 4),  # wheel speeds w [rad/s]
    ("integrals", 4),  # the PI loops' integrals of the speed error [rad]
    ("references", 4),  # the wheel-speed references held since the last command period [rad/s]
    ("phase", 1),  # time since those references were taken [s]
    ("true_pose", 3),  # where the robot is: x, y [m], theta [rad]
    ("odometry", 3),  # where its wheel odometry says it is
)
WHEELED_STATE_SIZE = sum(size for _, size in WHEELED_STATE)


def wheel_loop_step(params: WheelParams, speeds, integrals, references, h):
    """One explicit-Euler sub-step h [s] of the four loops of the module docstring: (speeds, integrals) after it.

    Numbers or CasADi symbols (the emulator and Ugv.fmu run this same code). Anti-windup: the
    integral stops while the output is saturated in the direction of the error.
    """
    error = references - speeds
    voltage = params.kp * error + params.ki * integrals
    winding_up = ca.logic_and(ca.fabs(voltage) >= params.max_voltage, voltage * error > 0)
    integrals = ca.if_else(winding_up, integrals, integrals + error * h)
    voltage = ca.fmin(ca.fmax(voltage, -params.max_voltage), params.max_voltage)
    speeds = speeds + h * (params.motor_gain * voltage - speeds) / params.motor_time_constant
    return speeds, integrals


def wheel_accelerations(params: WheelParams, speeds, integrals, references):
    """dw/dt [rad/s2] of the motors now: (K V - w) / tau, V the loops' (clipped) output."""
    voltage = params.kp * (references - speeds) + params.ki * integrals
    voltage = ca.fmin(ca.fmax(voltage, -params.max_voltage), params.max_voltage)
    return (params.motor_gain * voltage - speeds) / params.motor_time_constant


def _parts(z):
    parts, start = {}, 0
    for name, size in WHEELED_STATE:
        parts[name] = z[start:start + size]
        start += size
    return parts


def held_wheels(z: ca.SX) -> ca.SX:
    """The wheeled robot's state z stopped dead: the commanded velocity, wheel speeds, PI integrals and held
    references zero; the commanded, true and odometry poses and the command phase kept."""
    x = _parts(z)
    commanded = ca.vertcat(x["commanded"][0:3], ca.DM.zeros(3))
    zeros4 = ca.DM.zeros(4)
    return ca.vertcat(commanded, zeros4, zeros4, zeros4, x["phase"], x["true_pose"], x["odometry"])


def wheeled_robot_expressions(model, ugv: UgvParams, wheels: WheelParams, slip, start, extra: list):
    """(z0, substep(z, u, h), outputs(z, u)) of the paper's chain on one robot, as CasADi expressions.

    ``model`` is the robot's cosim.ugv.UgvModel (``extra`` its parameter symbols, if any), ``start`` the
    start pose (3), ``slip`` the fraction of the wheels' motion lost at the ground. Each sub-step: every
    ``command_period`` the wheel-speed references become T_kin of the commanded velocity in the body frame
    (turned by the odometry's heading, which is all the robot knows); the PI loops and motors track them;
    the commanded motion integrates the (saturated) acceleration command; the robot moves by (1 - slip)
    times the forward kinematics of its wheel speeds, the odometry by all of it. Outputs (cosim.ugv's
    UGV_FMU_OUTPUTS): the odometry pose and velocity, the held references, the true acceleration, and
    the true pose and velocity.
    """
    def world(theta, body_vector):  # a planar body-frame vector in the world, R_0i(theta)' v
        return body_rotation(theta).T @ body_vector

    kinematics, forward = wheel_matrix_expression(ugv), forward_matrix_expression(ugv)
    z, u, h = ca.SX.sym("z", WHEELED_STATE_SIZE), ca.SX.sym("u", 3), ca.SX.sym("h")
    x = _parts(z)
    period = wheels.command_period
    due = x["phase"] >= period * (1.0 - 1e-9)
    commanded = x["commanded"]
    body_command = ca.vertcat(body_rotation(x["odometry"][2]) @ commanded[3:5], commanded[5])
    references = ca.if_else(due, kinematics @ body_command, x["references"])
    phase = ca.if_else(due, 0.0, x["phase"])
    speeds, integrals = wheel_loop_step(wheels, x["speeds"], x["integrals"], references, h)
    body = forward @ speeds
    true_pose, odometry = x["true_pose"], x["odometry"]
    ground = 1.0 - slip
    true_next = true_pose + h * ground * ca.vertcat(world(true_pose[2], body[0:2]), body[2])
    odometry_next = odometry + h * ca.vertcat(world(odometry[2], body[0:2]), body[2])
    substep = ca.vertcat(model.step(commanded, u, h, *extra), speeds, integrals, references, phase + h,
                         true_next, odometry_next)

    body = forward @ x["speeds"]
    body_rate = forward @ wheel_accelerations(wheels, x["speeds"], x["integrals"], x["references"])
    true_velocity = ground * ca.vertcat(world(true_pose[2], body[0:2]), body[2])
    turning = ca.vertcat(-true_velocity[1], true_velocity[0]) * true_velocity[2]  # d(R' v)/dt = R' dv/dt + w J R' v
    true_acceleration = ca.vertcat(ground * world(true_pose[2], body_rate[0:2]) + turning, ground * body_rate[2])
    outputs = ca.vertcat(odometry, world(odometry[2], body[0:2]), body[2], x["references"], true_acceleration,
                         true_pose, true_velocity)
    zeros4 = ca.DM.zeros(4)
    z0 = ca.vertcat(start, ca.DM.zeros(3), zeros4, zeros4, zeros4, period, start, start)
    return z0, (z, u, h, substep), (z, u, outputs)

