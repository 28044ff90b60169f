"""Typed errors a user of the library can cause."""

from __future__ import annotations


class CosimError(Exception):
    """Base class of every error this package raises on purpose."""


class ParameterError(CosimError, ValueError):
    """One or more parameter values are invalid.

    The message lists every problem at once, one per line, each naming the
    field, the value and what is allowed.
    """

    def __init__(self, problems: list[str]):
        self.problems = list(problems)
        super().__init__("; ".join(self.problems))


class EquilibriumError(CosimError):
    """No static equilibrium exists (or none was found) for the given inputs."""
