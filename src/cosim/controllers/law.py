"""The interface every controller kind implements, and what it is given.

A controller kind (``controller.kind`` of Mpc.fmu) is one class implementing
``ControlLaw`` and one line in cosim.controllers.registry.CONTROLLERS.
Measurements and commands are inertial-frame SI quantities.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from ..parameters import PlantParams, UgvParams
from ..robot_layout import MOTION
from ..controller_status import ControllerStatus


#: The measured state of each robot, in the order of a row of Measurement.ugv.
UGV_FIELDS: tuple[str, ...] = MOTION


@dataclass(frozen=True)
class Measurement:
    """What a controller sees at one sample (each a numpy array).

    Balloon: position [m], attitude phi, theta, psi [rad], velocity [m/s], attitude rates [rad/s].
    Payload: position [m], velocity [m/s], swing phi_P, theta_P [rad], swing rates [rad/s].
    ugv: one row per robot, x, y [m], theta [rad], vx, vy [m/s], omega [rad/s].
    wind: vx, vy, vz [m/s] (assumed held over any prediction).
    ground_force: the ground's normal force on the payload [N] (0 where not measured: the payload hangs).
    """

    balloon_position: np.ndarray
    balloon_attitude: np.ndarray
    balloon_velocity: np.ndarray
    balloon_rates: np.ndarray
    payload_position: np.ndarray
    payload_velocity: np.ndarray
    swing: np.ndarray
    swing_rates: np.ndarray
    ugv: np.ndarray
    wind: np.ndarray
    ground_force: float = 0.0

    def ugv_field(self, *names: str) -> np.ndarray:
        """Columns of ``ugv`` by field name (UGV_FIELDS), one row per robot."""
        return self.ugv[:, [UGV_FIELDS.index(n) for n in names]]


@dataclass(frozen=True)
class Command:
    """One sample's output: accelerations (one row per robot: ax, ay [m/s2], alpha [rad/s2]), status, why,
    and what the law estimated (by name, e.g. cosim.mpc.prediction.DISTURBANCE_FIELDS [N]; may be empty)."""

    accelerations: np.ndarray
    status: ControllerStatus
    message: str = ""
    estimates: Mapping[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class ControllerSetup:
    """What a controller is built from: the FMU's parameter values (by FMU name), the prediction model's
    plant (built on demand: only model-based controllers need it) and the robots' limits."""

    values: Mapping[str, Any]
    model: Callable[[], PlantParams]
    ugv: UgvParams
    sample_time: float  # [s]: the controller's communication step
    compiled_folders: tuple[Path, ...] = ()  # read-only folders of model code compiled at the build (Mpc.fmu's)


class ControlLaw(Protocol):
    """A controller kind: built by ``from_setup``, ``sample`` once per control period.

    ``check(values)`` (a classmethod) raises ParameterError for bad values of the kind's own
    parameters; Mpc.fmu checks every kind's, so a bad value never goes unnoticed because another
    kind runs.
    """

    horizon: int  # how many future reference samples ``sample`` wants (1: only the next)
    notes: list[str]  # what building it cost that the log should say (Mpc.fmu warns of each once)

    def set_latency(self, latency: float) -> None:
        """The time [s] from a measurement to its command taking effect (Mpc.fmu: its communication step);
        told once, before the first sample."""

    def sample(self, t: float, measured: Measurement, preview: np.ndarray) -> Command:
        """The command for the next period; ``preview`` holds the references at t + latency + k T_s,
        k = 0..horizon - 1 (when the command's intervals end)."""

    def memory(self) -> Any:
        """The law's internal state, as plain data (FMU get/set state)."""

    def restore(self, memory: Any) -> None:
        """Go back to a state ``memory`` returned."""


ControllerKind = type  # a class implementing ControlLaw, with from_setup and check classmethods
