"""Declarations of FMU variables and the units they use."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from ..parameters import Bounds, quantity_fields

Causality = Literal["parameter", "input", "output"]
VariableType = Literal["Real", "Integer", "String", "Boolean"]

#: SI base-unit exponents of every unit the FMUs use (FMI 2.0 UnitDefinitions/BaseUnit).
UNIT_BASES: dict[str, dict[str, int]] = {
    "1": {},
    "s": {"s": 1},
    "1/s": {"s": -1},
    "1/s2": {"s": -2},
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
    "kg": {"kg": 1},
    "kg/m3": {"kg": 1, "m": -3},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N/m": {"kg": 1, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
    "K": {"K": 1},
    "Pa": {"kg": 1, "m": -1, "s": -2},
}


@dataclass(frozen=True)
class Variable:
    """One FMU variable.

    ``depends_on`` (outputs only) lists the inputs the output depends on
    directly within a communication point (FMI ModelStructure dependencies).
    """

    name: str
    causality: Causality
    description: str
    unit: str | None = None
    start: float | int | str | bool | None = None
    type: VariableType = "Real"
    depends_on: tuple[str, ...] = ()
    bounds: Bounds | None = None  # the allowed range (declared as min/max; open ends are checked by the FMU)

    def __post_init__(self) -> None:
        if self.unit is not None and self.unit not in UNIT_BASES:
            raise ValueError(f"variable {self.name}: unit {self.unit!r} is not in UNIT_BASES")

    @property
    def variability(self) -> str:
        """FMI variability: fixed for parameters, continuous for Real signals, else discrete."""
        if self.causality == "parameter":
            return "fixed"
        return "continuous" if self.type == "Real" else "discrete"


def _variable_type(value: object) -> VariableType:
    """The FMI type of a parameter value (bool before int: bool is an int in Python)."""
    if isinstance(value, bool):
        return "Boolean"
    if isinstance(value, str):
        return "String"
    return "Integer" if isinstance(value, int) else "Real"


def parameter_variables(prefix: str, defaults: object, names: tuple[str, ...] | None = None) -> list[Variable]:
    """FMU parameters '<prefix>.<field>' ('<field>' if prefix is '') for the fields of a parameter dataclass.

    Start values come from ``defaults``; units and descriptions from the field
    metadata (parameters.quantity). ``names`` restricts the fields (default: all
    fields that carry a unit).
    """
    result = []
    for f in quantity_fields(defaults, names):
        start = getattr(defaults, f.name)
        kind = _variable_type(start)
        unit = (f.metadata["unit"] or None) if kind == "Real" else None
        name = f"{prefix}.{f.name}" if prefix else f.name
        bounds = f.metadata.get("bounds") if kind in ("Real", "Integer") else None
        result.append(Variable(name, "parameter", f.metadata["doc"], unit, start, kind, bounds=bounds))
    return result
