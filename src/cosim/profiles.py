"""Feed-forward UGV acceleration profiles of the paper's validation experiments.

A rest-to-rest move: constant acceleration +a for t_accel, coasting at
v = a t_accel for t_coast, constant deceleration -a for t_accel. The distance
covered is a t_accel (t_accel + t_coast) [m].
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .errors import ParameterError
from .parameters import N_UGV
from .robot_layout import robot_name


def move_sign(t, start, t_accel, t_coast):
    """+1 while a rest-to-rest move accelerates, -1 while it decelerates, 0 otherwise.

    tau = t - start: +1 for 0 <= tau < t_accel, -1 for t_accel + t_coast <= tau < 2 t_accel + t_coast.
    Numbers or CasADi symbols (the native Profile.fmu compiles it).
    """
    tau = t - start
    accelerating = ca.logic_and(tau >= 0.0, tau < t_accel)
    decelerating = ca.logic_and(tau >= t_accel + t_coast, tau < 2 * t_accel + t_coast)
    return ca.if_else(accelerating, 1.0, ca.if_else(decelerating, -1.0, 0.0))


#: The timing parameters of Profile.fmu's moves, shared by every UGV.
MOVE_TIMING: tuple[str, ...] = ("amplitude", "start", "t_accel", "t_coast")


def move_parameters(robots: int = N_UGV) -> tuple[str, ...]:
    """Profile.fmu's Real parameters of the moves, in the order of the input p of profile_fmu_functions."""
    return MOVE_TIMING + tuple(f"{robot_name(i)}.direction_{axis}" for i in range(1, robots + 1) for axis in "xy")


def profile_fmu_functions(robots: int = N_UGV) -> dict[str, ca.Function]:
    """profile_moves(t, p) -> [ax, ay, alpha] per UGV (alpha = 0): every UGV's move of the shared timing
    along its direction (0, 0: it stays). The table mode is read by the C model (fmus/native/c/profile.c)
    as ProfileTable reads it."""
    t, p = ca.SX.sym("t"), ca.SX.sym("p", len(move_parameters(robots)))
    amplitude, start, t_accel, t_coast = p[0], p[1], p[2], p[3]
    sign = move_sign(t, start, t_accel, t_coast)
    outputs = []
    for i in range(robots):
        outputs += [sign * amplitude * p[4 + 2 * i], sign * amplitude * p[5 + 2 * i], 0.0]
    return {"profile_moves": ca.Function("profile_moves", [t, p], [ca.vertcat(*outputs)], ["t", "p"], ["a"])}


@dataclass(frozen=True)
class RestToRestMove:
    """A rest-to-rest move along a unit direction in the ground plane."""

    direction: tuple[float, float]  # unit vector of the motion [-]
    amplitude: float  # acceleration magnitude a [m/s^2]
    start: float = 1.0  # time the move begins [s]
    t_accel: float = 2.0  # duration of each of the acceleration and deceleration phases [s]
    t_coast: float = 0.0  # duration of the constant-velocity phase [s]

    def __post_init__(self) -> None:
        problems = []
        norm = float(np.hypot(*self.direction))
        if not np.isfinite(norm) or abs(norm - 1.0) > 1e-9:
            problems.append(f"RestToRestMove.direction = {self.direction!r}: must be a unit vector")
        for name in ("amplitude", "start", "t_accel", "t_coast"):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0 or (name in ("amplitude", "t_accel") and value == 0):
                problems.append(f"RestToRestMove.{name} = {value!r}: must be finite and > 0 (>= 0 for start, t_coast)")
        if problems:
            raise ParameterError(problems)

    def acceleration(self, t: float) -> np.ndarray:
        """Inertial acceleration [ax, ay] at time t [m/s^2] (piecewise constant; move_acceleration)."""
        sign = float(move_sign(t, self.start, self.t_accel, self.t_coast))
        return sign * self.amplitude * np.asarray(self.direction, dtype=float)

    @property
    def distance(self) -> float:
        """Distance covered by the whole move [m]."""
        return self.amplitude * self.t_accel * (self.t_accel + self.t_coast)

    @property
    def end(self) -> float:
        """Time the robot is at rest again [s]."""
        return self.start + 2 * self.t_accel + self.t_coast


def paper_case(case: int, amplitude: float = 0.05, start: float = 1.0, t_accel: float = 2.0,
               t_coast: float = 0.0) -> list[RestToRestMove]:
    """The moves of UGVs 1..3 in the paper's experiment Case 1 (all along +X),
    Case 2 (all along +Y) or Case 3 (UGV 1 along +X, UGVs 2 and 3 along -X: apart)."""
    directions = {
        1: [(1.0, 0.0)] * 3,
        2: [(0.0, 1.0)] * 3,
        3: [(1.0, 0.0), (-1.0, 0.0), (-1.0, 0.0)],
    }
    if case not in directions:
        raise ParameterError([f"case = {case!r}: the paper's experiments are 1, 2 and 3"])
    return [RestToRestMove(d, amplitude, start, t_accel, t_coast) for d in directions[case]]
