"""Errors of the master algorithm, each naming what the user can fix."""

from __future__ import annotations

from typing import Sequence


class OrchestratorError(Exception):
    """Base class of the master's errors."""


class ScenarioError(OrchestratorError):
    """A scenario, connection, parameter or file the user gave is invalid (exit code 2)."""


class FmuCallError(OrchestratorError):
    """An FMI function of one instance returned a failing status (exit code 1).

    ``messages`` holds that instance's log messages; the text ends with the
    last error-level ones.
    """

    def __init__(self, instance: str, function: str, status: str, messages: Sequence = ()):
        self.instance = instance
        self.function = function
        self.status = status
        self.messages = list(messages)
        errors = [m.text for m in self.messages if m.status == "error"]
        errors = errors or [m.text for m in self.messages if m.status in ("fatal", "discard")]
        detail = f": {errors[-1]}" if errors else ""
        super().__init__(f"{instance}: {function} returned {status}{detail}")


class FmuStepDiscarded(FmuCallError):
    """fmi2DoStep returned fmi2Discard: the instance could not complete the step."""


class RunTimeout(OrchestratorError):
    """A run took longer than its wall-time limit (RunOptions.wall_limit): it ends as failed (exit code 1)."""
