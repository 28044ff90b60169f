"""Feed-forward UGV acceleration profiles of the paper's validation experiments.

A rest-to-rest move: constant acceleration +a for t_accel, coasting at
v = a t_accel for t_coast, constant deceleration -a for t_accel. The distance
covered is a t_accel (t_accel + t_coast) [m].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ParameterError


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
        """Inertial acceleration [ax, ay] at time t [m/s^2] (piecewise constant)."""
        tau = t - self.start
        if 0.0 <= tau < self.t_accel:
            sign = 1.0
        elif self.t_accel + self.t_coast <= tau < 2 * self.t_accel + self.t_coast:
            sign = -1.0
        else:
            sign = 0.0
        return sign * self.amplitude * np.asarray(self.direction, dtype=float)

    @property
    def distance(self) -> float:
        """Distance covered by the whole move [m]."""
        return self.amplitude * self.t_accel * (self.t_accel + self.t_coast)

    @property
    def end(self) -> float:
        """Time the robot is at rest again [s]."""
        return self.start + 2 * self.t_accel + self.t_coast


def paper_case(case: int, amplitude: float = 0.05, start: float = 1.0, t_accel: float = 2.0, t_coast: float = 0.0) -> list[RestToRestMove]:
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
