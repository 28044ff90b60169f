"""Real-time pacing: communication points against a monotonic wall clock on an absolute schedule.

The k-th step must end at wall time start + (t_k - t_0) / factor. The pacer
sleeps until 2 ms before that deadline and spins for the rest (plain sleep is
late by 0.1-0.3 ms in CPython), so lateness does not accumulate (no drift).
Lateness is how far past its deadline a communication point is released: the
wall time past the deadline when the step's work ended late, else the wake-up
error of the wait (microseconds with the spin). A step whose work ends after the
next deadline has started is a missed deadline. Work is the wall time from a
communication point's release to the end of the next step's work (the margin
left is the step minus the work).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

SPIN = 0.002  # [s] spin instead of sleeping for the last part of the wait


@dataclass
class RealTimePacer:
    """Holds a run to the wall clock at ``factor`` times real time and records its lateness."""
    factor: float = 1.0  # simulated seconds per wall second
    base_step: float = 0.05  # [s] of simulated time per step
    lateness: list[float] = field(default_factory=list)
    work: list[float] = field(default_factory=list)
    missed: int = 0
    _start: float | None = None
    _released: float | None = None
    _worst: float = 0.0  # the largest lateness so far [s], kept by live()

    def start(self) -> None:
        """Start the wall clock at simulated time 0 of the pacing."""
        self._start = self._released = time.perf_counter()

    def wait_for(self, simulated_elapsed: float) -> None:
        """Block until the wall deadline of ``simulated_elapsed`` seconds of simulation."""
        deadline = self._start + simulated_elapsed / self.factor
        now = time.perf_counter()
        self.work.append(now - self._released)
        if now > deadline:
            if now - deadline > self.base_step / self.factor:
                self.missed += 1
        else:
            if deadline - now > SPIN:
                time.sleep(deadline - now - SPIN)
            while (now := time.perf_counter()) < deadline:
                pass
        self.lateness.append(now - deadline)
        self._released = now

    def live(self) -> dict:
        """The lateness so far [s], cheaply, for a live view: the last step's, the largest, missed deadlines."""
        last = self.lateness[-1] if self.lateness else 0.0
        self._worst = max(self._worst, last)
        return {"last_s": last, "max_s": self._worst, "missed": self.missed, "steps": len(self.lateness)}

    def summary(self) -> dict:
        """Lateness and work per step statistics [s], for metadata.json."""
        values = np.array(self.lateness) if self.lateness else np.zeros(1)
        worst = int(np.argmax(values))
        return {
            "real_time_factor_target": self.factor,
            "lateness_median_s": float(np.median(values)),
            "lateness_p99_s": float(np.percentile(values, 99)),
            "lateness_max_s": float(values.max()),
            "lateness_max_at_s": (worst + 1) * self.base_step,  # simulated time of the latest communication point
            "missed_deadlines": self.missed,
            "work_p99_s": float(np.percentile(self.work, 99)) if self.work else 0.0,
            "work_max_s": float(max(self.work)) if self.work else 0.0,
            "steps": len(self.lateness),
        }
