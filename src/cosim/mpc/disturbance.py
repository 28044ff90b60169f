"""The offset-free MPC's disturbance observer: the constant forces the prediction model lacks.

The prediction state is augmented with d (cosim.mpc.prediction.DISTURBANCE_FIELDS),
constant over the horizon (dd/dt = 0). Each sample compares a measurement with what the
previous sample's plan predicted for it, and moves the estimate towards the force that
explains the difference:

    d_k = d_{k-1} + lambda argmin_delta |e_k - S delta|^2,

with e_k the balloon and payload states' error and S their sensitivity to d in that
plan (tensions eliminated by the taut tethers, as in the QP), and the gain lambda =
``disturbance_gain`` / (1 + (|v_B| / ``disturbance_speed``)^2), v_B the balloon's
velocity: for a constant mismatch at rest the estimate's error falls by (1 - lambda)
per sample. The estimate is of constant forces; while the balloon moves, forces that
grow with its speed (a drag coefficient other than the model's) read as one, so the
gain falls with the speed squared, as their size does (measured: a gain constant
through the moves left the estimate off after them and the payload 1.2 cm off at
30 s; bench/offset_free.py).

At the first sample, if the balloon and payload are at rest, the estimate starts at
the trim: the disturbances (in the directions the tensions cannot take up) that make
the measured state a rest state of the model (MpcController._static_balance), so a
steady wind is known before the first move. The plan's node next to the measurement is compared: with a
latency tau = T_s, x_1 (at t_k itself); with tau < T_s, x_2 (at t_k + tau), against
the measurement carried over tau under the command already committed (the nonlinear
shooting). The plan's nodes keep the tethers taut; a nonlinear shooting of a whole
sample under the plan's tensions would not, and its error during moves reads as a
disturbance. With d in the prediction, a plant at rest at the reference is a rest
state of the augmented model, so the tracking error goes to zero (the standard
offset-free construction; Pannocchia and Rawlings 2003). lambda = 0 switches it off
(d = 0, the paper's MPC).

The estimate is held while the payload is within ``ground_clearance`` of the ground:
the ground's reaction is a force the model lacks only until lift-off.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: Relative singular-value cut-off of the least-squares step: directions of d that move the prediction less than
#: this fraction of the most visible one are left alone (the taut tethers take them up; estimating them would
#: amplify noise into forces the tensions then absorb, down to infeasible tension bounds).
RCOND = 1e-2


@dataclass
class DisturbanceObserver:
    """The estimate d and what its next update needs (the module docstring)."""

    gain: float  # lambda
    n_d: int
    estimate: np.ndarray = field(init=False)
    expected: np.ndarray | None = None  # the plan's node to compare with, optimised states
    bridge_inputs: np.ndarray | None = None  # u over [t_k, t_k + tau] (None: tau = T_s, no carrying over)
    wind: np.ndarray | None = None  # the wind [m/s] the plan assumed
    sensitivity: np.ndarray | None = None  # S, rows: the balloon and payload states

    def __post_init__(self) -> None:
        self.estimate = np.zeros(self.n_d)

    @property
    def active(self) -> bool:
        """Whether it estimates at all (gain > 0)."""
        return self.gain > 0.0

    @property
    def ready(self) -> bool:
        """Whether a plan is there to compare the next measurement with."""
        return self.active and self.expected is not None

    def update(self, error: np.ndarray, relative_speed: float = 0.0) -> None:
        """One step towards the force explaining ``error`` = measured - expected (balloon and payload rows),
        with the gain divided by 1 + ``relative_speed``^2 (the module docstring)."""
        if not self.ready:
            return
        step, *_ = np.linalg.lstsq(self.sensitivity, error, rcond=RCOND)
        if np.all(np.isfinite(step)):
            self.estimate = self.estimate + self.gain / (1.0 + relative_speed**2) * step

    def remember(self, expected: np.ndarray, bridge_inputs: np.ndarray | None, wind: np.ndarray,
                 sensitivity: np.ndarray) -> None:
        """What this sample's plan predicts for the next measurement (the module docstring)."""
        self.expected = expected.copy()
        self.bridge_inputs = None if bridge_inputs is None else bridge_inputs.copy()
        self.wind, self.sensitivity = wind.copy(), sensitivity.copy()

    def forget(self) -> None:
        """No plan to compare the next measurement with (after a failed solve, or on the ground)."""
        self.expected = self.bridge_inputs = self.wind = self.sensitivity = None

    def as_data(self) -> dict:
        """Plain lists (an FMU state saves them)."""
        def listed(array):
            return None if array is None else np.asarray(array).tolist()
        return {"estimate": listed(self.estimate), "expected": listed(self.expected),
                "bridge_inputs": listed(self.bridge_inputs), "wind": listed(self.wind),
                "sensitivity": listed(self.sensitivity)}

    def restore(self, data: dict) -> None:
        """Back to ``as_data``'s state."""
        def array(value):
            return None if value is None else np.array(value, dtype=float)
        self.estimate, self.expected = array(data["estimate"]), array(data["expected"])
        self.bridge_inputs, self.wind = array(data["bridge_inputs"]), array(data["wind"])
        self.sensitivity = array(data["sensitivity"])
