"""Real-time pacing: communication points against a monotonic wall clock on an absolute schedule.

The k-th step must end at wall time start + (t_k - t_0) / factor. The pacer
sleeps until 2 ms before that deadline and spins for the rest (plain sleep is
late by 0.1-0.3 ms in CPython), so lateness does not accumulate (no drift).
Lateness is the wall time past the deadline when the step's work was done;
a step whose work ends after the next deadline has started is a missed deadline.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

SPIN = 0.002  # [s] spin instead of sleeping for the last part of the wait


@dataclass
class RealTimePacer:
    factor: float = 1.0  # simulated seconds per wall second
    base_step: float = 0.05  # [s] of simulated time per step
    lateness: list[float] = field(default_factory=list)
    missed: int = 0
    _start: float | None = None

    def start(self) -> None:
        self._start = time.perf_counter()

    def wait_for(self, simulated_elapsed: float) -> None:
        """Block until the wall deadline of ``simulated_elapsed`` seconds of simulation."""
        deadline = self._start + simulated_elapsed / self.factor
        now = time.perf_counter()
        late = now - deadline
        if late > 0:
            self.lateness.append(late)
            if late > self.base_step / self.factor:
                self.missed += 1
            return
        self.lateness.append(0.0)
        if deadline - now > SPIN:
            time.sleep(deadline - now - SPIN)
        while time.perf_counter() < deadline:
            pass

    def summary(self) -> dict:
        values = np.array(self.lateness) if self.lateness else np.zeros(1)
        return {
            "real_time_factor_target": self.factor,
            "lateness_median_s": float(np.median(values)),
            "lateness_p99_s": float(np.percentile(values, 99)),
            "lateness_max_s": float(values.max()),
            "missed_deadlines": self.missed,
            "steps": len(self.lateness),
        }
