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
from ..errors import ParameterError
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
        """Validate the parameters and build the model (ParameterError listing every problem)."""
        names = [f.name for f in fields(WindParams)]
        (params,) = build_parameters([("WindParams", "", lambda: WindParams(**{n: self.values[n] for n in names}))])
        self.generator = GustGenerator(params)

    def advance(self, t: float, dt: float) -> None:
        """Advance the model from t over dt [s] (Component.advance)."""
        self.generator.step(dt)

    def compute_outputs(self) -> dict[str, Any]:
        """The outputs at the current time, by FMU variable name."""
        return dict(zip(WIND_NAMES, self.generator.wind.tolist()))

    def initial_outputs(self) -> dict[str, Any]:
        """Outputs available in initialisation mode: the wind at the start, from the parameters set so far (a plant
        connected to it then starts at rest in that wind); calm air while they are not valid."""
        try:
            self.setup()
        except ParameterError:
            return {name: 0.0 for name in WIND_NAMES}
        return self.compute_outputs()

    def internal_state(self) -> Any:
        """The model's own state, as plain data (for FMU get/set state)."""
        return self.generator.state()

    def restore_internal(self, internal: Any) -> None:
        """Go back to a state internal_state returned."""
        self.generator.restore(internal)
