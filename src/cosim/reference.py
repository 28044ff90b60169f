"""Payload reference trajectories: a waypoint table held between rows.

Text form (an FMU String parameter): rows "t x y z" separated by ';' or new
lines, times strictly increasing [s], positions [m], e.g.
"0 0 0 0; 5 0.2 -0.2 0.4; 10 0.4 -0.4 0.4". Before the first row the first
row holds; after the last, the last.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ParameterError

#: The paper's closed-loop scenario (Results, Simulation): lift to 0.4 m, move diagonally, set down at 0.1 m.
PAPER_WAYPOINTS = "0 0 0 0; 5 0.2 -0.2 0.4; 10 0.4 -0.4 0.4; 15 0.6 -0.6 0.4; 20 0.8 -0.8 0.25; 25 1.0 -1.0 0.1"


@dataclass(frozen=True)
class WaypointTable:
    """Rows of (t [s], x [m], y [m], z [m]), zero-order hold between rows."""

    times: tuple[float, ...]
    positions: tuple[tuple[float, float, float], ...]

    @classmethod
    def parse(cls, text: str, name: str = "reference.waypoints") -> "WaypointTable":
        """Parse the text form; a bad row raises ParameterError naming row and content."""
        rows = [r.strip() for r in text.replace("\n", ";").split(";") if r.strip()]
        problems, times, positions = [], [], []
        for k, row in enumerate(rows, start=1):
            try:
                values = [float(v) for v in row.replace(",", " ").split()]
            except ValueError:
                problems.append(f"{name} row {k} = {row!r}: must be four numbers 't x y z'")
                continue
            if len(values) != 4 or not np.all(np.isfinite(values)):
                problems.append(f"{name} row {k} = {row!r}: must be four finite numbers 't x y z'")
                continue
            if times and values[0] <= times[-1]:
                problems.append(f"{name} row {k} = {row!r}: time {values[0]} s must be after {times[-1]} s")
                continue
            times.append(values[0])
            positions.append(tuple(values[1:]))
        if not rows:
            problems.append(f"{name} = {text!r}: needs at least one row 't x y z'")
        if problems:
            raise ParameterError(problems)
        return cls(tuple(times), tuple(positions))

    def at(self, t: float | np.ndarray) -> np.ndarray:
        """Reference position(s) at time(s) t, shape (3,) or (len(t), 3) [m]."""
        index = np.searchsorted(np.asarray(self.times), t, side="right") - 1
        return np.asarray(self.positions)[np.clip(index, 0, len(self.times) - 1)]
