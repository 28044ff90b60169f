"""A co-simulation scenario as plain data (what is connected to what, and how it is stepped).

Nothing here touches an FMU; ``orchestrator.checks`` validates a scenario
against the FMUs' model descriptions.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .algorithms import ALGORITHM_TYPES

ALGORITHMS: tuple[str, ...] = tuple(ALGORITHM_TYPES)


@dataclass(frozen=True)
class Endpoint:
    """One end of a connection: a variable of a component."""

    component: str
    variable: str

    def __str__(self) -> str:
        return f"{self.component}.{self.variable}"


@dataclass(frozen=True)
class Connection:
    """Data flows from ``source`` (an output) to ``target`` (an input)."""

    source: Endpoint
    target: Endpoint

    def __str__(self) -> str:
        return f"{self.source} -> {self.target}"


@dataclass(frozen=True)
class Component:
    """One FMU instance: its file, its communication step and its parameter values."""

    name: str
    fmu: Path
    step_ns: int | None = None  # communication step [ns]; None: the base step
    parameters: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class SharedParameter:
    """One value declared once and bound to parameters of several components.

    The components' own ``parameters`` already hold it (so every tool that reads
    only component parameters, such as libcosim reading an SSP, sees it); this
    record says where it went, for ``--set NAME=value``, ``cosim info`` and metadata.json.
    """

    name: str
    value: Any
    bindings: tuple[Endpoint, ...]  # component parameters it sets


#: A task criterion's value: a number, a flag or a word (orchestrator.verdict).
TaskValue = float | int | bool | str


@dataclass(frozen=True)
class Scenario:
    """A whole co-simulation: components, connections, time settings and the algorithm."""

    name: str
    components: tuple[Component, ...]
    connections: tuple[Connection, ...]
    base_step_ns: int
    stop_ns: int | None = None
    start_ns: int = 0
    algorithm: str = "jacobi"  # one of ALGORITHMS
    order: tuple[str, ...] = ()  # Gauss-Seidel order; empty: derived from the connections
    source: Path | None = None  # the file it was read from
    shared: tuple[SharedParameter, ...] = ()  # values declared once, bound to several components
    preset: str | None = None  # the application's named parameter set the shared values started from
    description: str = ""  # one line: what the scenario shows
    task: tuple[tuple[str, TaskValue], ...] = ()  # what a successful run achieves, for the application's judge
    # the connection templates it was written with (orchestrator.templates): (description, expansion), for
    # `cosim info`; their expansions are among ``connections``
    templates: tuple[tuple[str, tuple[Connection, ...]], ...] = ()

    @property
    def task_criteria(self) -> dict[str, TaskValue]:
        """The ``[task]`` criteria by name (orchestrator.verdict): what the application's judge checks."""
        return dict(self.task)

    def component(self, name: str) -> Component:
        """The component called ``name`` (KeyError if there is none)."""
        for c in self.components:
            if c.name == name:
                return c
        raise KeyError(name)

    def shared_parameter(self, name: str) -> SharedParameter | None:
        """The shared parameter called ``name``, if declared."""
        return next((p for p in self.shared if p.name == name), None)

    def step_of(self, name: str) -> int:
        """Communication step of a component [ns]."""
        step = self.component(name).step_ns
        return self.base_step_ns if step is None else step
