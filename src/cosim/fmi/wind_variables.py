"""Wind.fmu's variables: steady wind plus seeded first-order gusts (cosim.wind; fmus/native/c/wind.c).

Outputs  wind.vx, wind.vy, wind.vz [m/s]: the wind over the last step's end (connect to the plant's
         inputs of the same names)
Params   mean_x, mean_y, mean_z [m/s], intensity [m/s], vertical_ratio, time_constant [s], seed
"""

from __future__ import annotations

from ..plant import WIND_NAMES
from ..wind import WindParams
from .variables import Variable, parameter_variables


def wind_variables() -> list[Variable]:
    """Every variable of Wind.fmu (the names are a contract)."""
    variables = parameter_variables("", WindParams())
    for name, axis in zip(WIND_NAMES, "xyz"):
        variables.append(Variable(name, "output", f"wind velocity, inertial {axis}", "m/s"))
    return variables
