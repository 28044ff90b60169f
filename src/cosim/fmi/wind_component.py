"""Wind: steady wind plus seeded first-order gusts (cosim.wind), as an FMU core.

Outputs  wind.vx, wind.vy, wind.vz [m/s]: the wind over the last step's end (connect to the plant's
         inputs of the same names)
Params   mean_x, mean_y, mean_z [m/s], intensity [m/s], vertical_ratio, time_constant [s], seed
"""

from __future__ import annotations

from dataclasses import fields
from typing import Any

from ..plant import WIND_NAMES
from ..wind import GustGenerator, WindParams
from ..parameters import build_parameters
from .component import Component
from .variables import Variable, parameter_variables


def wind_variables() -> list[Variable]:
    """Every variable of Wind.fmu (the names are a contract)."""
    variables = parameter_variables("", WindParams())
    for name, axis in zip(WIND_NAMES, "xyz"):
        variables.append(Variable(name, "output", f"wind velocity, inertial {axis}", "m/s"))
    return variables


class WindComponent(Component):
    """The gust generator behind Wind.fmu."""

    def __init__(self) -> None:
        super().__init__(wind_variables())
        self.generator: GustGenerator | None = None

    def setup(self) -> None:
        names = [f.name for f in fields(WindParams)]
        (params,) = build_parameters([("WindParams", "", lambda: WindParams(**{n: self.values[n] for n in names}))])
        self.generator = GustGenerator(params)

    def advance(self, t: float, dt: float) -> None:
        self.generator.step(dt)

    def compute_outputs(self) -> dict[str, Any]:
        return dict(zip(WIND_NAMES, self.generator.wind.tolist()))

    def initial_outputs(self) -> dict[str, Any]:
        return {name: 0.0 for name in WIND_NAMES}

    def internal_state(self) -> Any:
        return self.generator.state()

    def restore_internal(self, internal: Any) -> None:
        self.generator.restore(internal)
