"""Wind: a steady wind plus seeded gusts, a first-order (Dryden-type) Gauss-Markov process per axis.

Per axis i (inertial x, y, z), gust g_i [m/s] with intensity sigma_i [m/s] and
correlation time tau [s] (Dryden's first-order form has tau = L / V for a gust
length scale L [m] at airspeed V; for a balloon at near-zero airspeed tau is a
parameter of its own):

    dg/dt = -g / tau + sigma sqrt(2 / tau) xi(t),   xi white, unit intensity

sampled exactly over a step dt: g+ = a g + sigma sqrt(1 - a^2) n, a = exp(-dt / tau),
n ~ N(0, 1) from a numpy Generator seeded with ``seed``; g starts from its
stationary law N(0, sigma^2). Stationary: E g = 0, std g = sigma, corr(g(t), g(t + s))
= exp(-|s| / tau). Wind = mean + g. The vertical intensity is ``vertical_ratio``
times the horizontal one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .parameters import NON_NEGATIVE, POSITIVE, bound_problems, quantity, raise_if_problems


@dataclass(frozen=True)
class WindParams:
    mean_x: float = quantity(0.0, "m/s", "steady wind, inertial x")
    mean_y: float = quantity(0.0, "m/s", "steady wind, inertial y")
    mean_z: float = quantity(0.0, "m/s", "steady wind, inertial z")
    intensity: float = quantity(0.0, "m/s", "gust intensity sigma (standard deviation) of each horizontal axis", NON_NEGATIVE)
    vertical_ratio: float = quantity(0.5, "1", "vertical gust intensity / horizontal", NON_NEGATIVE)
    time_constant: float = quantity(5.0, "s", "gust correlation time tau", POSITIVE)
    seed: int = quantity(0, "1", "seed of the gust generator (same seed, same gusts)")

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
        return self.intensity * np.array([1.0, 1.0, self.vertical_ratio])

    @property
    def mean(self) -> np.ndarray:
        return np.array([self.mean_x, self.mean_y, self.mean_z])


class GustGenerator:
    """The wind of ``WindParams`` at the times it is stepped to (see the module docstring)."""

    def __init__(self, params: WindParams):
        self.params = params
        self._random = np.random.default_rng(params.seed)
        self.gust = params.sigma * self._random.standard_normal(3)

    @property
    def wind(self) -> np.ndarray:
        """Current wind [m/s], inertial (mean + gust)."""
        return self.params.mean + self.gust

    def step(self, dt: float) -> np.ndarray:
        """Advance by dt [s] (exact sampling of the process) and return the wind."""
        a = math.exp(-dt / self.params.time_constant)
        self.gust = a * self.gust + self.params.sigma * math.sqrt(1.0 - a * a) * self._random.standard_normal(3)
        return self.wind

    def state(self) -> dict:
        return {"gust": self.gust.tolist(), "random": self._random.bit_generator.state}

    def restore(self, state: dict) -> None:
        self.gust = np.array(state["gust"])
        self._random.bit_generator.state = state["random"]
