"""Balloon-payload-UGV model library: the one source of the equations.

Every FMU bundles this package; the orchestrator never imports it.
"""

from .errors import CosimError, EquilibriumError, ParameterError
from .parameters import (
    EARTH_LAB,
    MARS,
    BalloonParams,
    Environment,
    PayloadParams,
    PlantParams,
    TetherParams,
    UgvParams,
    environment,
    net_buoyancy,
)

__all__ = [
    "CosimError",
    "EquilibriumError",
    "ParameterError",
    "EARTH_LAB",
    "MARS",
    "BalloonParams",
    "Environment",
    "PayloadParams",
    "PlantParams",
    "TetherParams",
    "UgvParams",
    "environment",
    "net_buoyancy",
]
__version__ = "0.1.0"
