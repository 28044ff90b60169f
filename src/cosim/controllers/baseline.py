"""Baseline payload controller: a proportional-derivative law, not an MPC.

It moves the UGV formation so that the payload follows its reference:

    horizontal (all UGVs alike):  a_f = k_p (r_ref - r_P)_xy - k_d v_P,xy
    vertical (formation size):    a_r,i = -(k_z (z_ref - z_P) - k_dz v_P,z) e_r,i
    formation damping:            -k_v (v_i - mean_j v_j)

a_i = a_f + a_r,i - k_v (v_i - v_mean), clipped to |a| <= a_max per axis;
e_r,i is the unit vector from the formation centroid to UGV i (moving the
UGVs inwards raises the payload). Yaw acceleration is zero.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..parameters import NON_NEGATIVE, bound_problems, quantity, raise_if_problems


@dataclass(frozen=True)
class BaselineGains:
    """Gains of the PD law (module docstring)."""

    kp: float = quantity(0.05, "1/s2", "horizontal position gain", NON_NEGATIVE)
    kd: float = quantity(0.3, "1/s", "horizontal payload velocity gain", NON_NEGATIVE)
    kz: float = quantity(0.1, "1/s2", "height gain (radial formation acceleration per m)", NON_NEGATIVE)
    kdz: float = quantity(0.3, "1/s", "vertical payload velocity gain", NON_NEGATIVE)
    kv: float = quantity(0.5, "1/s", "damping of the UGVs' velocities relative to the formation", NON_NEGATIVE)
    a_max: float = quantity(0.1, "m/s2", "acceleration limit per axis", NON_NEGATIVE)

    def __post_init__(self) -> None:
        raise_if_problems(bound_problems(self))


def baseline_command(
    gains: BaselineGains,
    reference: np.ndarray,
    payload_position: np.ndarray,
    payload_velocity: np.ndarray,
    ugv_positions: np.ndarray,
    ugv_velocities: np.ndarray,
) -> np.ndarray:
    """UGV accelerations (n x 3) [m/s2, m/s2, rad/s2] from the law in the module docstring (in C: csrc/baseline.c,
    which the native Mpc.fmu runs)."""
    from ..mpc.numerics import mpc_numerics

    values = (gains.kp, gains.kd, gains.kz, gains.kdz, gains.kv, gains.a_max)
    return mpc_numerics().baseline_command(values, reference, payload_position, payload_velocity, ugv_positions,
                                           ugv_velocities)
