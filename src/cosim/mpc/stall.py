"""Robots that do not follow their commands: a robot stopped dead (its wheels held, a motor fault), found
at a sample and planned as standing still from then on.

Every sample the plan says how fast each robot will move at the next one (its velocity at t + tau under
the committed command, then the plan's next acceleration over T_s - tau; the robots are double
integrators, so this is exact for a robot that follows its commands). A robot whose measured speed
there falls short of it by more than ``stall_speed`` [m/s] and is less than half of it
(|v_planned| - |v_measured| > max(stall_speed, |v_planned| / 2)) is taken as stopped; a robot
that only lags (its wheel loops) or slips (5 %: 5 % slower) is not (tests/test_wheels_in_loop.py).
A stopped robot's accelerations are held at zero in every later plan (bounds a = 0), and, with more
than three robots (the others can carry the load; with three each is needed), its tether is let go
slack: its tension is 0 in the prediction, and the balloon is kept inside the sphere the tether
allows, K_i <= (L - SLACK_MARGIN)^2 (a soft bound; MpcController). The others carry the load
(measured: the payload held within 0.1 m, RMS 0.04 m, where a taut tether to the stopped robot
left it wandering 0.28 m, RMS 0.09 m: bench/robot_count.py, now and at commit ebf7559). The finding
is kept for the rest of the run (a controller restart clears it): a robot that stopped once is not
trusted again. Found by speed, so a robot that stops while standing still is found once a plan moves it.

What the others do then (``stall_response``): "hold" (default) holds the payload where it was measured
when the robot was found stopped, a safe stop: with one tether anchored to a fixed point the balloon
can only move on a sphere about it, and the rest of the task may be out of reach (moving the payload
on drags the balloon down). "continue" keeps tracking the reference as far as the plans reach.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np


StallResponse = Literal["hold", "continue"]
#: What the other robots do once one is found stopped (the module docstring).
STALL_RESPONSES: tuple[str, ...] = ("hold", "continue")


@dataclass
class StallMonitor:
    """Which robots stopped following their commands (the module docstring)."""

    stall_speed: float  # [m/s] shortfall of the measured speed that finds a robot stopped; inf: never
    count: int  # robots
    expected: np.ndarray | None = None  # (count, 2) [m/s]: the plan's velocity of each robot at the next sample
    stopped: set[int] = field(default_factory=set)  # 0-based robot indices
    hold_point: np.ndarray | None = None  # [m]: the measured payload when the first robot was found stopped

    def check(self, measured: np.ndarray, payload: np.ndarray) -> list[int]:
        """The robots newly found stopped by their measured velocities (count, 2) [m/s]; they join ``stopped``,
        and the first one found sets ``hold_point`` to the measured ``payload`` position [m]."""
        if self.expected is None:
            return []
        planned = np.linalg.norm(self.expected, axis=1)
        shortfall = planned - np.linalg.norm(np.asarray(measured, dtype=float), axis=1)
        found = [i for i in range(self.count)
                 if shortfall[i] > max(self.stall_speed, 0.5 * planned[i]) and i not in self.stopped]
        if found and self.hold_point is None:
            self.hold_point = np.asarray(payload, dtype=float).copy()
        self.stopped.update(found)
        return found

    def expect(self, velocities: np.ndarray | None) -> None:
        """The plan's velocities of every robot (count, 2) [m/s] at the next sample (None: no plan)."""
        self.expected = None if velocities is None else np.asarray(velocities, dtype=float).copy()

    def moving(self) -> np.ndarray:
        """(count,) 1.0 for a robot that follows its commands, 0.0 for one found stopped."""
        return np.array([0.0 if i in self.stopped else 1.0 for i in range(self.count)])

    def as_data(self) -> dict:
        """Plain data for an FMU state."""
        def listed(array):
            return None if array is None else array.tolist()
        return {"expected": listed(self.expected), "stopped": sorted(self.stopped), "hold_point": listed(self.hold_point)}

    def restore(self, data: dict) -> None:
        """Back to ``as_data()``."""
        self.expected = None if data["expected"] is None else np.array(data["expected"], dtype=float)
        self.stopped = set(int(i) for i in data["stopped"])
        self.hold_point = None if data["hold_point"] is None else np.array(data["hold_point"], dtype=float)
