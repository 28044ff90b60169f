"""Parameter dataclasses whose fields are CasADi symbols, for models whose parameters are inputs.

The model code (cosim.plant, cosim.ugv, ...) builds its expressions from a
parameter dataclass. Given numbers, the parameters become constants of the
expressions (the Python FMUs, the MPC); given symbols, they stay free and the
generated C takes them as an input vector ``p`` (the native FMUs). The same
source code builds both: the equations are written once.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import TypeVar

import casadi as ca

T = TypeVar("T")


def symbolic_copy(obj: T, names: Sequence[str], prefix: str, symbols: list[ca.SX]) -> T:
    """A copy of the dataclass ``obj`` whose fields ``names`` are new symbols called '<prefix>.<name>'.

    The symbols are appended to ``symbols`` in the order of ``names``. The copy skips the
    dataclass's validation (its values are not numbers yet): the FMU checks the numbers.
    """
    copy = object.__new__(type(obj))
    for f in dataclasses.fields(obj):
        object.__setattr__(copy, f.name, getattr(obj, f.name))
    for name in names:
        symbol = ca.SX.sym(f"{prefix}.{name}" if prefix else name)
        symbols.append(symbol)
        object.__setattr__(copy, name, symbol)
    return copy
