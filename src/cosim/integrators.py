"""Fixed-step integration of the plant over one communication step.

Within a step of length dt the UGVs move with the constant acceleration they
report at its start (second-order extrapolation of their inputs):

    r_i(t0 + tau) = r_i + v_i tau + 1/2 a_i tau^2,   v_i(t0 + tau) = v_i + a_i tau.

The step is divided into sub-steps no longer than ``max_substep`` and each is
taken with the classical 4th-order Runge-Kutta rule, so the accuracy depends
on the sub-step, not on the communication step.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

#: Default longest internal sub-step [s] (stable and accurate for the default stiffnesses).
DEFAULT_MAX_SUBSTEP = 2e-3


def extrapolate_ugv(ugv0: ca.SX, tau: ca.SX) -> ca.SX:
    """UGV inputs [x, y, vx, vy, ax, ay] per robot, tau seconds after ugv0, constant acceleration."""
    rows = []
    for i in range(ugv0.shape[0] // 6):
        x, y, vx, vy, ax, ay = (ugv0[6 * i + k] for k in range(6))
        rows += [x + vx * tau + 0.5 * ax * tau**2, y + vy * tau + 0.5 * ay * tau**2, vx + ax * tau, vy + ay * tau, ax, ay]
    return ca.vertcat(*rows)


def _extra_inputs(rhs: ca.Function) -> list[ca.SX]:
    """Symbols for the inputs of ``rhs`` after (x, ugv, wind): a parametric model's p."""
    return [ca.SX.sym(rhs.name_in(k), rhs.size1_in(k)) for k in range(3, rhs.n_in())]


def rk4_substep(rhs: ca.Function) -> ca.Function:
    """One RK4 step: (x, ugv0, wind, tau, h[, p]) -> x after h, with UGVs extrapolated from time tau."""
    x = ca.SX.sym("x", rhs.size1_in(0))
    ugv0 = ca.SX.sym("ugv0", rhs.size1_in(1))
    wind = ca.SX.sym("wind", 3)
    tau = ca.SX.sym("tau")
    h = ca.SX.sym("h")
    extra = _extra_inputs(rhs)

    def f(state: ca.SX, t: ca.SX) -> ca.SX:
        return rhs(state, extrapolate_ugv(ugv0, t), wind, *extra)

    k1 = f(x, tau)
    k2 = f(x + 0.5 * h * k1, tau + 0.5 * h)
    k3 = f(x + 0.5 * h * k2, tau + 0.5 * h)
    k4 = f(x + h * k3, tau + h)
    x_next = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("rk4_substep", [x, ugv0, wind, tau, h, *extra], [x_next])


def accumulating_substep(rhs: ca.Function, name: str = "acc_substep") -> ca.Function:
    """(acc = [x; tau], ugv0, wind, h[, p]) -> [x after h; tau + h]: n calls are one communication step.

    The Stepper folds it with mapaccum; the native BalloonPlant.fmu calls the same Function in a C loop.
    """
    substep = rk4_substep(rhs)
    acc = ca.SX.sym("acc", substep.size1_in(0) + 1)
    ugv0 = ca.SX.sym("ugv0", substep.size1_in(1))
    wind = ca.SX.sym("wind", 3)
    h = ca.SX.sym("h")
    extra = _extra_inputs(rhs)
    x, tau = acc[:-1], acc[-1]
    names = ["acc", "ugv0", "wind", "h", *(rhs.name_in(k) for k in range(3, rhs.n_in()))]
    return ca.Function(name, [acc, ugv0, wind, h, *extra], [ca.vertcat(substep(x, ugv0, wind, tau, h, *extra), tau + h)],
                       names, ["acc_next"])


class Stepper:
    """Advance the plant state over communication steps of any length.

    ``advance(x, ugv0, wind, dt)`` returns the state after ``dt`` seconds.
    One compiled function per number of sub-steps is cached.
    """

    def __init__(self, rhs: ca.Function, max_substep: float = DEFAULT_MAX_SUBSTEP):
        if not (math.isfinite(max_substep) and max_substep > 0):
            raise ValueError(f"max_substep = {max_substep!r}: must be a finite number > 0 s")
        self.max_substep = max_substep
        self._step = accumulating_substep(rhs)
        self._n_x = rhs.size1_in(0)
        self._n_ugv = rhs.size1_in(1)
        self._cache: dict[int, ca.Function] = {}

    def substeps(self, dt: float) -> int:
        """Number of sub-steps used for a communication step dt [s]."""
        return max(1, math.ceil(dt / self.max_substep - 1e-9))

    def _advance_function(self, n: int) -> ca.Function:
        if n not in self._cache:
            x = ca.SX.sym("x", self._n_x)
            ugv0 = ca.SX.sym("ugv0", self._n_ugv)
            wind = ca.SX.sym("wind", 3)
            dt = ca.SX.sym("dt")
            trajectory = self._step.mapaccum("fold", n)(ca.vertcat(x, 0), ugv0, wind, dt / n)
            self._cache[n] = ca.Function(f"advance_{n}", [x, ugv0, wind, dt], [trajectory[:-1, -1]])
        return self._cache[n]

    def prepare(self, dt: float) -> None:
        """Build the function for steps of dt [s] now (the first step of that length is then not slower)."""
        self._advance_function(self.substeps(dt))

    def advance(self, x, ugv0, wind, dt: float) -> np.ndarray:
        """State after dt seconds, as a flat numpy array."""
        return np.asarray(self._advance_function(self.substeps(dt))(x, ugv0, wind, dt)).ravel()
