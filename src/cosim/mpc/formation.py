"""The MPC's cost on the formation, the balloon's heading and the robots' rest: rows linear in the state.

For the optimised state x (cosim.mpc.controller, the robots' x, y, vx, vy kept) the cost
of one stage is |W (S x - s_ref)|^2 with, row by row:

- robot i's sideways offset  e_i . (r_i - c),  c = (1/n) sum_j r_j  the formation's centroid,
  e_i the unit vector perpendicular to d_i = r_i - c at the reference formation, rotated
  +90 deg (so the offsets' mean is, to first order, the formation's turn times |d_i|):
  target 0, scale ``formation_scale`` [m];
- the balloon's yaw psi_B against the reference psi_ref [rad], scale ``heading_scale``;
- its yaw rate dpsi_B/dt [rad/s] against 0, scale ``heading_rate_scale``;
- each robot's vx, vy [m/s] against 0, scale ``ugv_speed_scale``.

The reference formation and heading are those of the controller's first sample. The rows are built in C
(csrc/mpc_controller.c, cosim_mpc_hold_formation and cosim_mpc_state_cost; cosim.mpc.core calls them).
"""

from __future__ import annotations

#: Offsets closer than this to the centroid have no sideways direction [m]; such a robot gets no formation row.
MIN_RADIUS = 1e-6
