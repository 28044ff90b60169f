"""Extension points of the master, in libcosim's shape: observers see, manipulators change.

Neither gets the Simulation. An observer receives an ``Observable``: the time,
the step number, the components and their variables, and readers of named
values (grouped by FMI type in orchestrator.values). A manipulator receives a
``Manipulable``: the same read-only view plus ``set_modifier`` on inputs.

Call order within a run (orchestrator.master):

    observer.simulation_initialized(observable)   # once, after initialisation mode
    per base step at time t:
        manipulator.step_commencing(manipulable)  # before any input is set
        ... the algorithm sets inputs and steps the due components ...
        observer.step_complete(observable)        # time is now t + base step
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from .scenario import Endpoint

#: Modifier actions: the value replaces the input, or is added to it.
MODIFIER_ACTIONS: tuple[str, ...] = ("override", "bias")


@dataclass
class Modifier:
    """An override (value replaces) or bias (value is added) on a component input."""

    action: str
    value: Any
    original: Any = None  # value of an unconnected input before the modifier began

    def apply(self, value: Any) -> Any:
        """The modified value of an input whose unmodified value is ``value``."""
        return self.value if self.action == "override" else value + self.value


class ValueReader(Protocol):
    """Reads a fixed list of endpoints; ``read()`` gives their values in that order."""

    def read(self) -> list[Any]:
        """Current values, one per endpoint."""


class Observable(Protocol):
    """What an observer may see of a running simulation (read only)."""

    @property
    def time_ns(self) -> int:
        """Current simulated time [ns]."""

    @property
    def step_number(self) -> int:
        """Base steps completed since initialisation."""

    def components(self) -> tuple[str, ...]:
        """Component names, in the scenario's order."""

    def variables(self, component: str) -> Mapping[str, Any]:
        """Variable name -> fmpy ScalarVariable of one component (KeyError if unknown)."""

    def reader(self, endpoints: Sequence[Endpoint]) -> ValueReader:
        """A reader of these endpoints' current values (built once, read every step)."""


class Manipulable(Observable, Protocol):
    """What a manipulator may do: see, and modify inputs."""

    def set_modifier(self, endpoint: Endpoint, modifier: Modifier | None) -> None:
        """Start (or with None, end) an override or bias on an input."""


class Observer(Protocol):
    """Sees the simulation after initialisation and after every base step."""

    def simulation_initialized(self, observable: Observable) -> None:
        """Called once, after initialisation mode."""

    def step_complete(self, observable: Observable) -> None:
        """Called after each base step."""


class Manipulator(Protocol):
    """Changes inputs before every base step."""

    def step_commencing(self, manipulable: Manipulable) -> None:
        """Called before each base step's inputs are set."""
