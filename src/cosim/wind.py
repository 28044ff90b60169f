"""Wind: a steady wind plus seeded gusts, a first-order (Dryden-type) Gauss-Markov process per axis.

Per axis i (inertial x, y, z), gust g_i [m/s] with intensity sigma_i [m/s] and
correlation time tau [s] (Dryden's first-order form has tau = L / V for a gust
length scale L [m] at airspeed V; for a balloon at near-zero airspeed tau is a
parameter of its own):

    dg/dt = -g / tau + sigma sqrt(2 / tau) xi(t),   xi white, unit intensity

sampled exactly over a step dt: g+ = a g + sigma sqrt(1 - a^2) n, a = exp(-dt / tau),
n ~ N(0, 1) from a stream seeded with ``seed`` (SplitMix64 and Box-Muller, in the native
Wind.fmu, fmus/native/c/wind.c); g starts from its
stationary law N(0, sigma^2). Stationary: E g = 0, std g = sigma, corr(g(t), g(t + s))
= exp(-|s| / tau). Wind = mean + g. The vertical intensity is ``vertical_ratio``
times the horizontal one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .parameters import NON_NEGATIVE, POSITIVE, bound_problems, quantity, raise_if_problems


@dataclass(frozen=True)
class WindParams:
    """Steady wind and first-order gust parameters (Wind.fmu's parameters)."""
    mean_x: float = quantity(0.0, "m/s", "steady wind, inertial x")
    mean_y: float = quantity(0.0, "m/s", "steady wind, inertial y")
    mean_z: float = quantity(0.0, "m/s", "steady wind, inertial z")
    intensity: float = quantity(0.0, "m/s", "gust intensity sigma (standard deviation) of each horizontal axis", NON_NEGATIVE)
    vertical_ratio: float = quantity(0.5, "1", "vertical gust intensity / horizontal", NON_NEGATIVE)
    time_constant: float = quantity(5.0, "s", "gust correlation time tau", POSITIVE)
    seed: int = quantity(0, "1", "seed of the gust generator (same seed, same gusts)", NON_NEGATIVE)

    def __post_init__(self) -> None:
        problems = bound_problems(self)
        for name in ("mean_x", "mean_y", "mean_z"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value)):
                problems.append(f"WindParams.{name} = {value!r}: must be a finite number")
        if not isinstance(self.seed, int) or isinstance(self.seed, bool) or self.seed < 0:
            problems.append(f"WindParams.seed = {self.seed!r}: must be an integer >= 0")
        raise_if_problems(problems)

    @property
    def sigma(self) -> np.ndarray:
        """Gust standard deviations per axis [m/s]."""
        return self.intensity * np.array([1.0, 1.0, self.vertical_ratio])

    @property
    def mean(self) -> np.ndarray:
        """The steady wind [m/s]."""
        return np.array([self.mean_x, self.mean_y, self.mean_z])


#: Wind.fmu's Real parameters, in the order of the input p of wind_fmu_functions.
WIND_FMU_PARAMETERS: tuple[str, ...] = ("mean_x", "mean_y", "mean_z", "intensity", "vertical_ratio", "time_constant")


def wind_fmu_functions() -> dict[str, ca.Function]:
    """What Wind.fmu computes, as Functions of the gust g (3), three standard normals n and p:

    wind_start(n, p) -> g0 = sigma n; wind_step(g, n, dt, p) -> a g + sigma sqrt(1 - a^2) n, a = exp(-dt / tau);
    wind_outputs(g, p) -> mean + g. sigma = intensity [1, 1, vertical_ratio].
    """
    p = ca.SX.sym("p", len(WIND_FMU_PARAMETERS))
    mean, intensity, ratio, tau = p[0:3], p[3], p[4], p[5]
    sigma = intensity * ca.vertcat(1.0, 1.0, ratio)
    g, n, dt = ca.SX.sym("g", 3), ca.SX.sym("n", 3), ca.SX.sym("dt")
    a = ca.exp(-dt / tau)
    return {
        "wind_start": ca.Function("wind_start", [n, p], [sigma * n], ["n", "p"], ["g0"]),
        "wind_step": ca.Function("wind_step", [g, n, dt, p], [a * g + sigma * ca.sqrt(1.0 - a * a) * n],
                                 ["g", "n", "dt", "p"], ["g_next"]),
        "wind_outputs": ca.Function("wind_outputs", [g, p], [mean + g], ["g", "p"], ["wind"]),
    }
