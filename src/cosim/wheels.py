"""The wheel level below the CKM: four PI wheel-speed loops driving motors with a first-order lag.

Per wheel, with reference w_ref [rad/s], speed w [rad/s] and encoder angle q [rad]:

    e = w_ref - w,   V = k_p e + k_i int(e) dt  (clipped to +-V_max, anti-windup by clamping)
    tau dw/dt = K V - w          (motor with time constant tau [s], gain K [rad/s per V])
    dq/dt = w,   counts = floor(q * N / (2 pi))   (encoder with N counts per revolution)

The robot's ground velocity is (1 - slip) times the forward kinematics of the
wheel speeds (slip in [0, 1)); ``watchdog_timeout`` is how long the robot runs
on its last command before it stops its wheels (default 250 ms).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .parameters import NON_NEGATIVE, POSITIVE, Bounds, UgvParams, bound_problems, quantity, raise_if_problems
from .ugv import forward_matrix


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

    def __post_init__(self) -> None:
        problems = bound_problems(self)
        raise_if_problems(problems)


@dataclass
class WheelDrive:
    """State and integration of the four wheel loops (explicit Euler on sub-steps of at most 1 ms)."""

    params: WheelParams = field(default_factory=WheelParams)
    speeds: np.ndarray = field(default_factory=lambda: np.zeros(4))
    integrals: np.ndarray = field(default_factory=lambda: np.zeros(4))
    angles: np.ndarray = field(default_factory=lambda: np.zeros(4))

    def step(self, references: np.ndarray, dt: float) -> None:
        """Track the wheel speed ``references`` [rad/s] over ``dt`` [s] (1 ms sub-steps)."""
        p = self.params
        n = max(1, math.ceil(dt / 1e-3))
        h = dt / n
        references = np.asarray(references, dtype=float)
        for _ in range(n):
            error = references - self.speeds
            voltage = p.kp * error + p.ki * self.integrals
            saturated = np.abs(voltage) >= p.max_voltage
            self.integrals = np.where(saturated & (np.sign(voltage) == np.sign(error)), self.integrals,
                                      self.integrals + error * h)
            voltage = np.clip(voltage, -p.max_voltage, p.max_voltage)
            self.speeds = self.speeds + h * (p.motor_gain * voltage - self.speeds) / p.motor_time_constant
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
