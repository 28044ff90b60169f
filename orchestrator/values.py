"""Values of FMU variables grouped by FMI type: the one place that does it.

FMI 2.0 reads and writes variables per type (fmi2GetReal, fmi2GetInteger,
fmi2GetBoolean, fmi2GetString). ``ValueBlock`` takes a fixed list of variables
of one instance in any order, groups them by type once, and reads or writes
them all in that order: Reals and Integers through the instance's preallocated
blocks (the master's hot path), the other types through its typed calls.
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

    def block(self, kind: str, refs: list[int]) -> Any:
        """A preallocated reader/writer (get(), set(values)) of one fixed list of references of FMI type ``kind``,
        or None if the instance has none for that type."""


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
        self._blocks = {kind: instance.block(kind, refs) for kind, (_, refs) in self._groups.items()}
        #: One type only, with a block: one call gives the values in order (the common case, read every step).
        self._single = next(iter(self._blocks.values())) if len(self._groups) == 1 else None

    def __len__(self) -> int:
        return len(self.variables)

    def read(self) -> list[Any]:
        """Current values, one per variable, in order."""
        if self._single is not None:
            return self._single.get()
        values: list[Any] = [None] * len(self.variables)
        for kind, (positions, refs) in self._groups.items():
            block = self._blocks[kind]
            got = block.get() if block is not None else self._instance.get_typed(kind, refs)
            for position, value in zip(positions, got):
                values[position] = value
        return values

    def write(self, values: Sequence[Any]) -> None:
        """Set every variable; ``values`` in the block's order, already of each variable's type."""
        if self._single is not None:
            self._single.set(values)
            return
        for kind, (positions, refs) in self._groups.items():
            chosen = [values[p] for p in positions]
            block = self._blocks[kind]
            if block is not None:
                block.set(chosen)
            else:
                self._instance.set_typed(kind, refs, chosen)
