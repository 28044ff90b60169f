"""The MPC's quadratic program, reduced to the free accelerations, and its solvers.

Stage models x_{k+1} = A_k x_k + B_k u_k + d_k (k = 0..N-1, from the linearisation),
u_k = [T_k (tensions), a_k (UGV accelerations)], and the taut tethers linearised at
x_{k+1}, C_k x_{k+1} - E T_k = h_k (E = diag(e), each tether's compliance e_i >= 0 in
its squared length, cosim.mpc.prediction.taut_compliance), fix the tensions of every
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
``solve_qp`` solves it with DAQP (a dual active-set method for small dense QPs,
exact active set; compiled from its pinned C sources, cosim.mpc.numerics) or OSQP (ADMM).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .numerics import MpcNumerics, mpc_numerics

QP_SOLVERS = ("daqp", "osqp")
DAQP_INFINITY = 1e30
DAQP_EQUALITY = 5  # sense flag: active and immutable
DAQP_SOFT = 8  # sense flag: may be violated, at a large cost


@dataclass
class CondensedQp:
    """0.5 U'HU + f'U subject to lower <= [U; A U] <= upper (the first len(U) rows are bounds).

    ``soft`` marks general rows that may be violated where no U keeps them (DAQP's soft
    constraints, a large penalty on the violation; OSQP keeps them hard).
    """

    hessian: np.ndarray
    gradient: np.ndarray
    constraints: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    soft: np.ndarray | None = None

    def with_rows(self, rows: np.ndarray) -> CondensedQp:
        """The QP with only the general constraint rows ``rows`` (indices), and all bounds."""
        n = len(self.gradient)
        rows = np.asarray(rows, dtype=int)
        keep = np.concatenate([np.arange(n), n + rows])
        soft = None if self.soft is None else self.soft[rows]
        return CondensedQp(self.hessian, self.gradient, self.constraints[rows], self.lower[keep], self.upper[keep], soft)

    def row_violation(self, u: np.ndarray) -> np.ndarray:
        """How far each general constraint row is outside its bounds at U (0 inside)."""
        n = len(self.gradient)
        values = self.constraints @ u
        return np.maximum(self.lower[n:] - values, 0.0) + np.maximum(values - self.upper[n:], 0.0)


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


def apply_each(matrices: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """M_k v_k for stacks M (K, r, c) and v (K, c)."""
    return (matrices @ vectors[:, :, None])[:, :, 0]


def difference_operator(n_stages: int, nu: int) -> np.ndarray:
    """D with (D U)_k = u_k - u_{k-1} (u_{-1} is supplied separately)."""
    size = n_stages * nu
    return np.eye(size) - np.eye(size, k=-nu)


def load_solver(solver: str) -> None:
    """Import ``solver``'s module now, not in the first solve (osqp with scipy.sparse takes about 0.1 s, a third of
    Mpc.fmu's imports: only a controller that uses it imports it)."""
    if solver == "osqp":
        import osqp  # noqa: F401
        import scipy.sparse  # noqa: F401


def solve_qp(qp: CondensedQp, solver: str, warm_start: np.ndarray | None = None,
             numerics: MpcNumerics | None = None) -> tuple[np.ndarray | None, str]:
    """(U, message): U is None when the solver found no solution, the message says why."""
    if len(qp.gradient) == 0:
        return np.zeros(0), "no free inputs"
    if solver == "daqp":
        return _solve_daqp(qp, numerics or mpc_numerics())
    return _solve_osqp(qp, warm_start)


def _solve_daqp(qp: CondensedQp, numerics: MpcNumerics) -> tuple[np.ndarray | None, str]:
    """DAQP compiled from its C sources (cosim.mpc.numerics)."""
    upper = np.minimum(qp.upper, DAQP_INFINITY)
    lower = np.maximum(qp.lower, -DAQP_INFINITY)
    sense = np.where(np.abs(upper - lower) <= 1e-12 * (1.0 + np.abs(upper)), DAQP_EQUALITY, 0).astype(np.intc)
    if qp.soft is not None:
        sense[len(qp.gradient):][qp.soft] |= DAQP_SOFT
    x, flag, iterations = numerics.qp_solve(qp.hessian, qp.gradient, qp.constraints, upper, lower, sense)
    if flag not in (1, 2) or not np.all(np.isfinite(x)):
        return None, f"daqp exit flag {flag} after {iterations} iterations"
    return x, f"daqp solved in {iterations} iterations"


def _solve_osqp(qp: CondensedQp, warm_start: np.ndarray | None) -> tuple[np.ndarray | None, str]:
    n = len(qp.gradient)
    import osqp  # imported by load_solver when the controller was built
    import scipy.sparse as sp

    a_matrix = sp.csc_matrix(np.vstack([np.eye(n), qp.constraints]))
    solver = osqp.OSQP()
    solver.setup(P=sp.triu(sp.csc_matrix(qp.hessian), format="csc"), q=qp.gradient, A=a_matrix,
                 l=qp.lower, u=qp.upper, verbose=False, eps_abs=1e-6, eps_rel=1e-6, max_iter=20000, polishing=True)
    if warm_start is not None:
        solver.warm_start(x=warm_start)
    result = solver.solve(raise_error=False)
    status = str(result.info.status)
    if result.x is None or not np.all(np.isfinite(result.x)) or not status.lower().startswith("solved"):
        return None, f"osqp: {status}"
    return np.asarray(result.x), f"osqp: {status}"
