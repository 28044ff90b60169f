"""The master algorithms: how the due components of one base step get their inputs and step (libcosim's
algorithm interface). A scenario names one (``algorithm = "jacobi"``); orchestrator.master.Simulation calls
``step`` once per base step, then publishes the outputs of ``publish_after``'s components.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Protocol


class Exchange(Protocol):
    """What an algorithm asks of the connections (orchestrator.master.Exchange)."""

    def deliver(self, name: str) -> None:
        """Set the connected inputs of component ``name`` from the published outputs."""

    def publish(self, names: Sequence[str]) -> None:
        """Read the connected outputs of these components: inputs see them from now on."""


class Algorithm(Protocol):
    """How the due components of one base step get their inputs and step (libcosim's algorithm)."""

    def step(self, due: Sequence[str], exchange: Exchange, do_step: Callable[[str], None]) -> None:
        """Set inputs and step every due component (``do_step(name)`` steps one)."""

    def publish_after(self, ended: Sequence[str]) -> Sequence[str]:
        """Components whose outputs are published once the base step has ended (``ended``: own step ended)."""


class Jacobi:
    """Every due component gets its inputs from the last published outputs, then all step.

    Outputs are published when a component's own step ends in simulated time.
    """

    def step(self, due: Sequence[str], exchange: Exchange, do_step: Callable[[str], None]) -> None:
        """Deliver all inputs first, then step all."""
        for name in due:
            exchange.deliver(name)
        for name in due:
            do_step(name)

    def publish_after(self, ended: Sequence[str]) -> Sequence[str]:
        """Those whose own step ended now."""
        return ended


class GaussSeidel:
    """Due components step one after another, each seeing the outputs of those before it."""

    def step(self, due: Sequence[str], exchange: Exchange, do_step: Callable[[str], None]) -> None:
        """Deliver, step and publish each in turn."""
        for name in due:
            exchange.deliver(name)
            do_step(name)
            exchange.publish([name])

    def publish_after(self, ended: Sequence[str]) -> Sequence[str]:
        """Nothing left: each published right after its step."""
        return ()


#: The master algorithms, by the name a scenario gives (the one list of them: orchestrator.scenario.ALGORITHMS
#: is its keys).
ALGORITHM_TYPES: dict[str, type] = {"jacobi": Jacobi, "gauss-seidel": GaussSeidel}
