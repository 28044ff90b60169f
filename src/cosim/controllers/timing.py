"""When a controller sample's command takes effect: the solve taking no time, its measured time, or a budget.

A co-simulation stops the clock while an FMU computes, so a controller that took 6 s for a 1 s sample
looks instant in the results. With ``compute_time = "measured"`` (or "budget") the command computed
from the measurement at t is published at the end of the first communication step that ends at or
after t + d, d the solve's measured wall time (or ``compute_budget``): n = max(1, ceil(d / h)) steps of
h. "instant" is n = 1 (the command one step after the measurement, as before). A command that takes
effect after the next sample was due (n h > T_s) is late (ControllerStatus.LATE); the controller is
busy until then and skips the samples that fall due meanwhile. Mpc.fmu's C implements it (fmus/native/c/mpc.c);
these are its parameters.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from ..parameters import POSITIVE, bound_problems, quantity, raise_if_problems

ComputeTime = Literal["instant", "measured", "budget"]
COMPUTE_TIMES: tuple[str, ...] = ("instant", "measured", "budget")
#: Relative tolerance of the step counts (a solve of exactly n steps takes n steps, whatever the rounding).
STEP_TOLERANCE = 1e-9


@dataclass(frozen=True)
class ComputeTiming:
    """How long a sample's computation is taken to last (the module docstring)."""

    compute_time: ComputeTime = quantity("instant", "", "when a sample's command takes effect: 'instant' (one "
                                         "communication step after its measurement), 'measured' (once its measured "
                                         "solve time has passed, rounded up to communication steps) or 'budget' "
                                         "(once compute_budget has passed)")
    compute_budget: float = quantity(0.1, "s", "the solve time assumed with compute_time = 'budget'", POSITIVE)

    def __post_init__(self) -> None:
        problems = bound_problems(self)
        if self.compute_time not in COMPUTE_TIMES:
            problems.append(f"ComputeTiming.compute_time = {self.compute_time!r}: allowed: {', '.join(COMPUTE_TIMES)}")
        raise_if_problems(problems)
