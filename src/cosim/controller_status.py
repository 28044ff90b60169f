"""What a controller reports with each command (Mpc.fmu's ``status`` output)."""

from __future__ import annotations

from enum import IntEnum


class ControllerStatus(IntEnum):
    """The status of one controller sample."""

    OK = 0  # the command is this sample's solution
    FALLBACK = 1  # the solve failed: the shifted previous plan is applied
    STOPPING = 2  # no plan to fall back on: the UGVs are braked to rest
    ROBOT_STOPPED = 3  # the command is this sample's solution, with a robot that stopped following its commands
    # planned standing still (cosim.mpc.stall)
    SOFT_BOUNDS = 4  # no plan kept every tether above its minimum tension: the plan nearest to it (bounds soft)
    LATE = 5  # the command took effect after the sample's deadline: the solve took longer than the sample time


def status_legend() -> str:
    """'0 ok, 1 fallback, 2 stopping, ...': the codes as the FMU describes its status output."""
    return ", ".join(f"{s.value} {s.name.lower()}" for s in ControllerStatus)
