"""The controller kinds, by the name Mpc.fmu's ``controller.kind`` takes, with what each is.

Mpc.fmu's C implements them (fmus/native/c/mpc.c: cosim_mpc_sample of csrc/mpc_controller.c for the MPCs,
csrc/baseline.c for the PD law) and takes this table as its list of choices (fmus/native/models.py).
"""

from __future__ import annotations

#: controller.kind -> what it is.
CONTROLLERS: dict[str, str] = {
    "ltv": "the paper's linear time-varying MPC (cosim.mpc)",
    "nmpc": "nonlinear MPC by SQP (cosim.mpc)",
    "baseline": "a PD law, not an MPC (cosim.controllers.baseline)",
}
