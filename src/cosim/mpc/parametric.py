"""The prediction model's physical parameters as a symbol vector p, so that its compiled code serves any values.

The MPC's model functions (cosim.mpc.controller) are built from a PlantParams whose fields shared with the
plant (cosim.presets.SHARED_GROUPS: env.*, balloon.*, payload.*, tether.*, Mpc.fmu's model parameters) are
symbols (cosim.symbolic); the generated C takes their values as its last input p, in the order of
``parameter_vector``. One compiled library then serves every parameter value: a campaign that varies the
model's balloon mass compiles nothing, and Mpc.fmu carries its libraries from the build.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..parameters import PlantParams, quantity_fields
from ..presets import SHARED_GROUPS, shared_values
from ..symbolic import symbolic_copy


def symbolic_params(params: PlantParams) -> tuple[PlantParams, ca.SX]:
    """A copy of ``params`` with every shared model field a symbol named as its FMU parameter, and the vector p
    of those symbols (the order of ``parameter_vector``). Counts and model choices stay ``params``' own."""
    copy = object.__new__(PlantParams)
    for field in PlantParams.__dataclass_fields__:
        object.__setattr__(copy, field, getattr(params, field))
    symbols: list[ca.SX] = []
    for prefix, attribute, names in SHARED_GROUPS:
        group = getattr(params, attribute)
        object.__setattr__(copy, attribute,
                           symbolic_copy(group, [f.name for f in quantity_fields(group, names)], prefix, symbols))
    return copy, ca.vertcat(*symbols)


def parameter_vector(params: PlantParams) -> np.ndarray:
    """The values of p for ``params`` (SI units, the order of ``symbolic_params``' symbols)."""
    return np.array([float(v) for v in shared_values(params).values()])
