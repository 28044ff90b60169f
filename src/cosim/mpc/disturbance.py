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

The observer is C (csrc/mpc_controller.c: estimate, expect; the least-squares step by one-sided Jacobi,
cosim_lstsq), part of each sample of cosim.mpc.core.
"""

from __future__ import annotations

#: Relative singular-value cut-off of the least-squares step: directions of d that move the prediction less than
#: this fraction of the most visible one are left alone (the taut tethers take them up; estimating them would
#: amplify noise into forces the tensions then absorb, down to infeasible tension bounds).
RCOND = 1e-2
