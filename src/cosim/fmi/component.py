"""Base class of the FMI-independent FMU cores.

Call order (as an FMI master drives it):

    set(parameter/input)* -> initialize() -> [get(output)* set(input)* step(t, dt)]* ...
    state() / restore(state) at any point after initialize()

Outputs are recomputed lazily: after a step or an input change they are
marked stale and ``compute_outputs`` runs on the next ``get``.
"""

from __future__ import annotations

import copy
import math
from typing import Any

from ..errors import CosimError
from .variables import Variable


#: A doStep must start within this fraction of the FMU's time (at least 1 s x this) of where the last one ended.
TIME_TOLERANCE = 1e-9
#: Switching times are compared with the FMU's time plus this share of the last communication step
#: (event_time; fmus/native/c/cosim_fmu.h's cosim_event_time is the same rule for the native FMUs).
EVENT_TOLERANCE = 1e-6


class StepError(CosimError):
    """A step could not be computed (bad input, divergence); the state is left at the step start."""


class Component:
    """Named values of one FMU plus the hooks a concrete component implements."""

    def __init__(self, variables: list[Variable]):
        self.variables: tuple[Variable, ...] = tuple(variables)
        self.by_name: dict[str, Variable] = {v.name: v for v in self.variables}
        if len(self.by_name) != len(self.variables):
            raise ValueError("duplicate variable names")
        self.values: dict[str, Any] = {v.name: v.start for v in self.variables if v.start is not None}
        self.time = 0.0
        self.last_step = 0.0  # [s] the last communication step size (0 before the first)
        self.initialized = False
        self.failure: str | None = None  # why the component cannot run (set by the slave glue)
        self.warnings: list[str] = []  # drained and logged with status warning by the slave glue
        self._outputs_stale = True

    # -- values ----------------------------------------------------------------------------
    def set(self, name: str, value: Any) -> None:
        """Set a parameter or input by FMU name (a fixed parameter only before initialisation)."""
        variable = self.by_name[name]
        if variable.causality == "output":
            return  # FMI forbids setting outputs; pythonfmu registers no setter for them anyway
        self.values[name] = value
        self._outputs_stale = self._outputs_stale or not self.initialized
        if variable.causality == "input":
            self._outputs_stale = True
            self.on_input_set(name)

    def get(self, name: str) -> Any:
        """The current value of a variable by FMU name (outputs computed on demand)."""
        if self.by_name[name].causality == "output" and self._outputs_stale:
            if self.initialized:
                self.values.update(self.compute_outputs())
                self._outputs_stale = False
            else:  # initialisation mode: what can be known from parameters and inputs alone
                self.values.update(self.initial_outputs())
        return self.values.get(name, 0.0)

    def get_safely(self, name: str) -> Any:
        """``get`` that never raises: if the outputs cannot be computed, the last values are returned."""
        try:
            return self.get(name)
        except Exception as error:  # noqa: BLE001 - a getter must not crash the FMI host
            self.failure = self.failure or f"outputs could not be computed: {type(error).__name__}: {error}"
            self._outputs_stale = False
            return self.values.get(name, float("nan"))

    def inputs(self, names: list[str]) -> list[float]:
        """Current values of ``names``, each checked to be finite (StepError naming the first bad one)."""
        result = []
        for name in names:
            value = float(self.values[name])
            if not math.isfinite(value):
                raise StepError(f"input {name} = {value!r} at t = {self.time:.6g} s: must be a finite number")
            result.append(value)
        return result

    # -- life cycle ------------------------------------------------------------------------
    def initialize(self) -> None:
        """Validate parameters and set up the model (raises ParameterError listing every problem)."""
        self.setup()
        self.initialized = True
        self._outputs_stale = True

    def step(self, t: float, dt: float) -> None:
        """Advance from t to t + dt; on StepError nothing changes.

        Refused: a step size that is not finite and > 0, one longer than
        ``longest_step()``, and a step that does not start at the FMU's time.
        """
        if not (math.isfinite(dt) and dt > 0):
            raise StepError(f"communication step size = {dt!r} s at t = {t:.6g} s: must be a finite number > 0")
        if not math.isfinite(t) or abs(t - self.time) > TIME_TOLERANCE * max(1.0, abs(self.time)):
            raise StepError(f"doStep from t = {t!r} s, but the FMU is at t = {self.time!r} s: a step must start "
                            "where the previous one ended (or at the experiment's start time)")
        longest = self.longest_step()
        if dt > longest:
            raise StepError(f"communication step size = {dt:g} s at t = {t:.6g} s: longer than this FMU "
                            f"integrates in one doStep ({longest:g} s); use shorter communication steps")
        self.time = t
        self.advance(t, dt)
        self.time = t + dt
        self.last_step = dt
        self._outputs_stale = True

    def event_time(self) -> float:
        """The time to compare switching times with [s]: the FMU's time plus EVENT_TOLERANCE of the last step, so
        that a host accumulating t += h in floating point (4.99999999999999 for 5) switches at the same step."""
        return self.time + EVENT_TOLERANCE * self.last_step

    def state(self) -> dict[str, Any]:
        """The whole state (values, time, internal state) as JSON-compatible data."""
        return {
            "values": copy.deepcopy(self.values),
            "time": self.time,
            "last_step": self.last_step,
            "initialized": self.initialized,
            "internal": self.internal_state(),
        }

    def restore(self, state: dict[str, Any]) -> None:
        """Go back to a state that ``state`` returned."""
        self.values = copy.deepcopy(state["values"])
        self.time = state["time"]
        self.last_step = state.get("last_step", 0.0)
        if state["initialized"] and not self.initialized:
            self.initialize()
        self.restore_internal(state["internal"])
        self._outputs_stale = True

    # -- hooks -----------------------------------------------------------------------------
    def setup(self) -> None:
        """Hook: validate the parameters and build the model (ParameterError listing every problem)."""
        raise NotImplementedError

    def advance(self, t: float, dt: float) -> None:
        """Hook: advance the model from t over dt [s]."""
        raise NotImplementedError

    def compute_outputs(self) -> dict[str, Any]:
        """Hook: the outputs at the current time, by FMU variable name."""
        raise NotImplementedError

    def internal_state(self) -> Any:
        """Hook: the model's own state as plain data."""
        raise NotImplementedError

    def restore_internal(self, internal: Any) -> None:
        """Hook: go back to a state internal_state returned."""
        raise NotImplementedError

    def longest_step(self) -> float:
        """The longest communication step [s] one doStep accepts (default: no limit)."""
        return math.inf

    def on_input_set(self, name: str) -> None:
        """Called after an input was set (default: nothing)."""

    def terminate(self) -> None:
        """fmi2Terminate: release what the component holds (default: nothing)."""

    def initial_outputs(self) -> dict[str, Any]:
        """Outputs available in initialisation mode, before ``initialize`` (default: none)."""
        return {}
