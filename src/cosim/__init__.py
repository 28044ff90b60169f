"""Balloon-payload-UGV model library: the one source of the equations.

The FMUs' C is generated from it and its own C (csrc); the orchestrator never imports it. The parameter
classes below load with their module (cosim.parameters) on first use, so that a module needing only part of
the library (cosim.controller_status, for a run's verdict) does not load their dataclasses.
"""

from importlib import import_module
from typing import Any

from .errors import CosimError, EquilibriumError, ParameterError

#: Names this package gives from cosim.parameters, loaded on first use (PEP 562).
PARAMETER_NAMES = ("EARTH_LAB", "MARS", "BalloonParams", "Environment", "PayloadParams", "PlantParams",
                   "TetherParams", "UgvParams", "environment", "net_buoyancy")

__all__ = ["CosimError", "EquilibriumError", "ParameterError", *PARAMETER_NAMES]
__version__ = "0.1.0"


def __getattr__(name: str) -> Any:
    if name in PARAMETER_NAMES:
        return getattr(import_module(".parameters", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
