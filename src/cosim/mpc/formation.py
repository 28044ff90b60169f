"""The MPC's cost on the formation, the balloon's heading and the robots' rest: rows linear in the state.

For the optimised state x (cosim.mpc.controller, the robots' x, y, vx, vy kept) the cost
of one stage is |W (S x - s_ref)|^2 with, row by row:

- robot i's sideways offset  e_i . (r_i - c),  c = (1/n) sum_j r_j  the formation's centroid,
  e_i the unit vector perpendicular to d_i = r_i - c at the reference formation, rotated
  +90 deg (so the offsets' mean is, to first order, the formation's turn times |d_i|):
  target 0, scale ``formation_scale`` [m];
- the balloon's yaw psi_B against the reference psi_ref [rad], scale ``heading_scale``;
- its yaw rate dpsi_B/dt [rad/s] against 0, scale ``heading_rate_scale``;
- each robot's vx, vy [m/s] against 0, scale ``ugv_speed_scale``.

The reference formation and heading are those of the controller's first sample.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .prediction import StateLayout

#: Offsets closer than this to the centroid have no sideways direction [m]; such a robot gets no formation row.
MIN_RADIUS = 1e-6


@dataclass(frozen=True)
class FormationReference:
    """The robots' planar offsets from their centroid (n, 2) [m] and the balloon's yaw [rad] to hold."""

    offsets: np.ndarray
    heading: float

    @classmethod
    def of(cls, positions: np.ndarray, heading: float) -> FormationReference:
        """The reference of robots at ``positions`` (n, 2) [m] under a balloon at yaw ``heading`` [rad]."""
        positions = np.asarray(positions, dtype=float)
        return cls(positions - positions.mean(axis=0), float(heading))

    def as_data(self) -> dict:
        """Plain lists (an FMU state saves them)."""
        return {"offsets": self.offsets.tolist(), "heading": self.heading}

    @classmethod
    def from_data(cls, data: dict) -> FormationReference:
        """Back from ``as_data``."""
        return cls(np.array(data["offsets"], dtype=float), float(data["heading"]))


def turn_angle(reference: FormationReference, positions: np.ndarray) -> float:
    """The formation's turn about its centroid from ``reference`` [rad], counter-clockwise positive.

    The least-squares rotation of the reference offsets onto the present ones (a Procrustes
    fit without scaling): atan2(sum d0 x d, sum d0 . d).
    """
    d = np.asarray(positions, dtype=float) - np.asarray(positions, dtype=float).mean(axis=0)
    d0 = reference.offsets
    cross = float(np.sum(d0[:, 0] * d[:, 1] - d0[:, 1] * d[:, 0]))
    return float(np.arctan2(cross, float(np.sum(d0 * d))))


@dataclass(frozen=True)
class StateCost:
    """Weighted rows W S (m, n_x) and weighted targets W s_ref (m) of the module's cost."""

    rows: np.ndarray
    targets: np.ndarray

    @classmethod
    def build(cls, reference: FormationReference, weights: dict[str, float], index, n_states: int) -> StateCost:
        """The rows for ``reference``; ``weights`` maps formation, heading, heading_rate, speed to w/scale;
        ``index(i, field)`` is where robot i's field sits in the optimised state."""
        rows, targets = [], []

        def add(coefficients: dict[int, float], target: float, weight: float) -> None:
            if weight <= 0.0:
                return
            row = np.zeros(n_states)
            for k, value in coefficients.items():
                row[k] += value
            rows.append(weight * row)
            targets.append(weight * target)

        n = len(reference.offsets)
        for i, d in enumerate(reference.offsets if weights["formation"] > 0.0 else ()):
            radius = float(np.hypot(*d))
            if radius < MIN_RADIUS:
                continue
            e = np.array([-d[1], d[0]]) / radius
            coefficients: dict[int, float] = {}
            for j in range(n):
                share = (1.0 if i == j else 0.0) - 1.0 / n
                coefficients[index(j, "x")] = coefficients.get(index(j, "x"), 0.0) + share * e[0]
                coefficients[index(j, "y")] = coefficients.get(index(j, "y"), 0.0) + share * e[1]
            add(coefficients, 0.0, weights["formation"])
        yaw, yaw_rate = StateLayout.balloon_attitude.start + 2, StateLayout.balloon_rates.start + 2
        add({yaw: 1.0}, reference.heading, weights["heading"])
        add({yaw_rate: 1.0}, 0.0, weights["heading_rate"])
        for i in range(n if weights["speed"] > 0.0 else 0):
            for field in ("vx", "vy"):
                add({index(i, field): 1.0}, 0.0, weights["speed"])
        if not rows:
            return cls(np.zeros((0, n_states)), np.zeros(0))
        return cls(np.array(rows), np.array(targets))
