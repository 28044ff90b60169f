"""Direct (single-process, no FMI) simulation of the plant driven by UGV
acceleration commands: the reference against which the FMUs are checked, and
the engine of the main demo.

Each communication step dt: the UGV accelerations u_i(t) are held, every UGV
advances exactly (double integrator), and the plant integrates with the UGVs
extrapolated at constant acceleration (integrators.Stepper).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .equilibrium import EquilibriumSolver
from .integrators import DEFAULT_MAX_SUBSTEP, Stepper
from .parameters import PlantParams, UgvParams
from .plant import PlantModel
from .ugv import UgvModel
from .robot_layout import robot_name

AccelerationCommand = Callable[[float, np.ndarray], np.ndarray]
"""(t [s], UGV states (n x 6)) -> accelerations (n x 3) [m/s^2, m/s^2, rad/s^2]."""


@dataclass
class SimulationResult:
    """Time series of a simulation: ``time`` [s] and one array per named signal."""

    time: np.ndarray
    signals: dict[str, np.ndarray] = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.signals[name]

    def write_csv(self, path) -> None:
        """CSV with a header line: 'time' then the signal names."""
        names = list(self.signals)
        table = np.column_stack([self.time] + [self.signals[n] for n in names])
        np.savetxt(path, table, delimiter=",", header=",".join(["time"] + names), comments="", fmt="%.10g")


def ugv_plant_inputs(ugv_states: np.ndarray, accelerations: np.ndarray) -> np.ndarray:
    """Plant ``ugv`` input [x, y, vx, vy, ax, ay] per robot from CKM states and accelerations."""
    s = np.asarray(ugv_states).reshape(-1, 6)
    a = np.asarray(accelerations).reshape(-1, 3)
    return np.column_stack([s[:, 0], s[:, 1], s[:, 3], s[:, 4], a[:, 0], a[:, 1]]).ravel()


def simulate(
    plant_params: PlantParams,
    ugv_params: UgvParams,
    ugv_start_xy: np.ndarray,
    command: AccelerationCommand,
    t_end: float,
    dt: float = 0.05,
    wind: np.ndarray | None = None,
    max_substep: float = DEFAULT_MAX_SUBSTEP,
    x0: np.ndarray | None = None,
) -> SimulationResult:
    """Simulate from the static equilibrium (or ``x0``) for t_end seconds in steps of dt."""
    plant = PlantModel(plant_params)
    ugv = UgvModel(ugv_params)
    stepper = Stepper(plant.rhs, max_substep)
    wind = np.zeros(3) if wind is None else np.asarray(wind, dtype=float)
    start = np.asarray(ugv_start_xy, dtype=float).reshape(-1, 2)
    ugv_states = np.zeros((start.shape[0], 6))
    ugv_states[:, 0:2] = start
    x = EquilibriumSolver(plant).solve(start, wind).x if x0 is None else np.asarray(x0, dtype=float)

    n_steps = int(round(t_end / dt))
    names = plant.output_names + [f"{robot_name(i + 1)}.{k}" for i in range(start.shape[0]) for k in ("ax", "ay")]
    rows = np.empty((n_steps + 1, len(names)))
    for k in range(n_steps + 1):
        t = k * dt
        u = np.array([np.asarray(ugv.saturate(a)).ravel() for a in np.asarray(command(t, ugv_states)).reshape(-1, 3)])
        inputs = ugv_plant_inputs(ugv_states, u)
        rows[k] = np.concatenate([np.asarray(plant.outputs(x, inputs, wind)).ravel(), u[:, 0:2].ravel()])
        if k == n_steps:
            break
        x = stepper.advance(x, inputs, wind, dt)
        ugv_states = np.array([np.asarray(ugv.step(s, a, dt)).ravel() for s, a in zip(ugv_states, u)])
    return SimulationResult(time=np.arange(n_steps + 1) * dt, signals={n: rows[:, i] for i, n in enumerate(names)})


def feedforward_command(moves) -> AccelerationCommand:
    """Command that plays one RestToRestMove per UGV (no rotation)."""

    def command(t: float, _states: np.ndarray) -> np.ndarray:
        return np.array([[*move.acceleration(t), 0.0] for move in moves])

    return command


def ring_positions(radius: float, count: int = 3, azimuth_offset: float = 0.0, centre=(0.0, 0.0)) -> np.ndarray:
    """UGV positions (count x 2) [m] on a circle, UGV i at azimuth offset + 2 pi (i-1)/count."""
    az = azimuth_offset + 2 * np.pi * np.arange(count) / count
    return np.column_stack([centre[0] + radius * np.cos(az), centre[1] + radius * np.sin(az)])
