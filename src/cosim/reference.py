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
        """Parse the text form (csrc/waypoints.c, which Mpc.fmu runs); ParameterError naming each bad row and its
        content."""
        from .mpc.numerics import mpc_numerics

        times, positions, problems = mpc_numerics().parse_waypoints(str(text), name)
        if problems:
            raise ParameterError(problems)
        return cls(tuple(map(float, times)), tuple(tuple(map(float, row)) for row in positions))

    def at(self, t: float | np.ndarray) -> np.ndarray:
        """Reference position(s) at time(s) t, shape (3,) or (len(t), 3) [m]: the row that holds then
        (csrc/waypoints.c's cosim_waypoint_index, as Mpc.fmu looks it up)."""
        from .mpc.numerics import mpc_numerics

        lookup, times = mpc_numerics().waypoint_index, np.asarray(self.times, dtype=float)
        positions = np.asarray(self.positions)
        if np.ndim(t) == 0:
            return positions[lookup(times, float(t))]
        return positions[[lookup(times, float(v)) for v in np.ravel(t)]].reshape(*np.shape(t), 3)
