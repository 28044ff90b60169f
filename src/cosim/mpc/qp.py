"""The MPC's quadratic program, reduced to the free accelerations, and its solvers.

Stage models x_{k+1} = A_k x_k + B_k u_k + d_k (k = 0..N-1, from the linearisation),
u_k = [T_k (tensions), a_k (UGV accelerations)], and the taut tethers linearised at
x_{k+1}, C_k x_{k+1} - E T_k = h_k (E = diag(e), each tether's compliance e_i >= 0 in
its squared length, cosim.mpc.numerics.MpcNumerics.compliance), fix the tensions of every
stage: C_k B_T,k - E is square (one tether length per tension), so

    T_k = F_k x_k + J_k a_k + t_k                 (``eliminate_tensions``)

and the dynamics become x_{k+1} = A~_k x_k + B~_k a_k + d~_k, with the taut
equalities holding for every choice of the accelerations. a_0 is committed (the
command already sent), so x_1 and T_0 are fixed, and with the states eliminated
too (``condense``) every state and tension is affine in the free accelerations
w = [a_1, ..., a_{N-1}]: X = G w + c, T = P w + p. The problem of
cosim.mpc.controller becomes

    min_w  sum_k |W_y (r_k - y_k)|^2 + |W_T (T_k - T_{k-1})|^2 + |W_a (a_k - a_{k-1})|^2
    s.t.   -a_max <= w <= a_max                          (bounds)
           T_min <= P w + p,  -v_max <= E (G w + c) <= v_max    (tensions, UGV speeds)
           -p_max <= E_p (G w + c) <= p_max                      (UGV positions)
           r_min <= r_P^nom + C_r (G w + c - x^nom) <= r_max     (payload box, soft)

a dense QP in 6 (N - 1) variables, with y_k ~ y_k^nom + C_y,k (x_k - x_k^nom).
DAQP (a dual active-set method for small dense QPs, exact active set; compiled from its pinned C sources,
csrc/daqp) solves it, in csrc/mpc_stage.c (called by each sample, csrc/mpc_controller.c). Everything here is C
(csrc/mpc_numerics.c through cosim.mpc.numerics); this module gives the pieces numpy shapes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .numerics import MpcNumerics, mpc_numerics

#: The QP solvers (MpcSettings.qp_solver): DAQP, from its C sources.
QP_SOLVERS = ("daqp",)


@dataclass
class TautElimination:
    """The tensions solved from the taut equalities, and the dynamics with them substituted.

    T_k = F_k x_k + J_k a_k + t_k, x_{k+1} = A_k x_k + B_k a_k + d_k (k = 0..N-1).
    """

    tension_state: np.ndarray  # F (N, n_T, nx)
    tension_accel: np.ndarray  # J (N, n_T, n_a)
    tension_offset: np.ndarray  # t (N, n_T)
    a: np.ndarray  # (N, nx, nx)
    b: np.ndarray  # (N, nx, n_a)
    d: np.ndarray  # (N, nx)


def eliminate_tensions(a_d: np.ndarray, b_d: np.ndarray, d: np.ndarray, taut_rows: np.ndarray,
                       taut_rhs: np.ndarray, n_tensions: int, compliance: np.ndarray | None = None,
                       slack: np.ndarray | None = None, numerics: MpcNumerics | None = None) -> TautElimination:
    """Solve C_k x_{k+1} - E T_k = h_k for T_k, with x_{k+1} = A_k x_k + [B_T, B_a]_k [T_k; a_k] + d_k.

    (C_k B_T,k - E) T_k = h_k - C_k (A_k x_k + B_a,k a_k + d_k), E = diag(``compliance``) (default 0:
    rigid tethers), except that a tether marked in ``slack`` (N, n_T) has T_k,i = 0 at that stage
    (its row replaced). Raises numpy.linalg.LinAlgError when the matrix is singular (rigid tethers
    with a tension pattern that changes no tether length: more than three of them, a self-stress).
    Computed by csrc/mpc_numerics.c (cosim.mpc.numerics).
    """
    numerics = numerics or mpc_numerics()
    return TautElimination(*numerics.eliminate_tensions(a_d, b_d, d, taut_rows, taut_rhs, n_tensions, compliance,
                                                        slack))


def condense(a_d: np.ndarray, b_d: np.ndarray, d: np.ndarray, x0: np.ndarray,
             numerics: MpcNumerics | None = None) -> tuple[np.ndarray, np.ndarray]:
    """G (N + 1, nx, N nu) and c (N + 1, nx) with x_k = G_k U + c_k, k = 0..N (G_0 = 0, c_0 = x0).

    One product per stage on [c_k, G_k]: x_{k+1} depends on u_0..u_k only, so the columns after them stay
    zero and are skipped. Computed by csrc/mpc_numerics.c (cosim.mpc.numerics).
    """
    return (numerics or mpc_numerics()).condense(a_d, b_d, d, x0)
