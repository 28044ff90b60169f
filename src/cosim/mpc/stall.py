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

The monitor is C (csrc/mpc_controller.c, cosim_mpc_check_stalls), part of each sample of cosim.mpc.core.
"""

from __future__ import annotations

from typing import Literal


StallResponse = Literal["hold", "continue"]
#: What the other robots do once one is found stopped (the module docstring).
STALL_RESPONSES: tuple[str, ...] = ("hold", "continue")
