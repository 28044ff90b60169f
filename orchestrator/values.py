"""Values of FMU variables grouped by FMI type: the one place that does it.

FMI 2.0 reads and writes variables per type (fmi2GetReal, fmi2GetInteger,
fmi2GetBoolean, fmi2GetString). ``ValueBlock`` takes a fixed list of variables
of one instance in any order, groups them by type once, and reads or writes
them all in that order: Reals through the instance's preallocated RealBlock
(the master's hot path), the other types through the instance's typed calls.
The master's connections, the recorder and ``FmuInstance.get_values`` /
``set_values`` all use it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol

#: The FMI 2.0 variable types, in the order the standard lists them.
FMI_TYPES: tuple[str, ...] = ("Real", "Integer", "Boolean", "String")


class TypedAccess(Protocol):
    """What a ValueBlock needs of an instance: typed get/set by value reference."""

    def get_typed(self, kind: str, refs: list[int]) -> list[Any]:
        """Values of ``refs``, all of FMI type ``kind``."""

    def set_typed(self, kind: str, refs: list[int], values: list[Any]) -> None:
        """Set ``refs``, all of FMI type ``kind``."""

    def real_block(self, refs: list[int]) -> Any:
        """A preallocated reader/writer of one fixed list of Real references."""


def group_by_type(variables: Sequence[Any]) -> dict[str, tuple[list[int], list[int]]]:
    """FMI type -> (positions in ``variables``, value references), for fmpy ScalarVariables."""
    groups: dict[str, tuple[list[int], list[int]]] = {}
    for position, variable in enumerate(variables):
        positions, refs = groups.setdefault(variable.type, ([], []))
        positions.append(position)
        refs.append(variable.valueReference)
    return groups


class ValueBlock:
    """A fixed list of variables of one instance, read and written together, in the list's order."""

    def __init__(self, instance: TypedAccess, variables: Sequence[Any]):
        self.variables = tuple(variables)
        self._instance = instance
        self._groups = group_by_type(self.variables)
        real_refs = self._groups.get("Real", ([], []))[1]
        self._reals = instance.real_block(real_refs) if real_refs else None
        #: Every variable a Real, so one fmi2GetReal gives the values in order (the common case, read every step).
        self._only_reals = set(self._groups) == {"Real"}

    def __len__(self) -> int:
        return len(self.variables)

    def read(self) -> list[Any]:
        """Current values, one per variable, in order."""
        if self._only_reals:
            return self._reals.get()
        values: list[Any] = [None] * len(self.variables)
        for kind, (positions, refs) in self._groups.items():
            got = self._reals.get() if kind == "Real" else self._instance.get_typed(kind, refs)
            for position, value in zip(positions, got):
                values[position] = value
        return values

    def write(self, values: Sequence[Any]) -> None:
        """Set every variable; ``values`` in the block's order, already of each variable's type."""
        for kind, (positions, refs) in self._groups.items():
            chosen = [values[p] for p in positions]
            if kind == "Real":
                self._reals.set(chosen)
            else:
                self._instance.set_typed(kind, refs, chosen)
