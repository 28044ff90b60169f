"""Exact zero-order-hold discretisation of many linear models at once.

For dx/dt = A_k x + B_k u + c_k, u held over dt, the exact discrete model is
x+ = A_d x + B_d u + d with

    expm(dt [[A, B, c], [0, 0, 0]]) = [[A_d, B_d, d], [0, I, 0], [0, 0, 1]].

``expm_augmented`` is the scaling-and-squaring Pade-13 method of Higham (2005,
SIAM J. Matrix Anal. Appl. 26(4)), the one scipy.linalg.expm uses, run on a
stack of block upper-triangular matrices M_k = [[X_k, Y_k], [0, Z]] with one
scaling for the whole stack (a horizon of 15 models costs a few batched BLAS
products instead of 15 separate calls), computing only the top block row (the
bottom one, Z's, is the same for every model and computed once).

``ZeroOrderHold`` puts the constant rows of the models into Z: the MPC's UGVs
are double integrators (dp/dt = v, dv/dt = a), the same in every model and
independent of the balloon, so only the 16 balloon rows are batched.

The method is implemented once, in C (csrc/mpc_numerics.c, through cosim.mpc.numerics); the functions here
give it numpy shapes.
"""

from __future__ import annotations

import numpy as np

from .numerics import MpcNumerics, mpc_numerics

PADE13_THETA = 5.371920351148152  # largest 1-norm for which Pade-13 is accurate to double precision (mpc_numerics.h)


def expm_augmented(x: np.ndarray, y: np.ndarray, z: np.ndarray | None = None,
                   state_scale: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(E, F, G) with expm([[X, Y], [0, Z]]) = [[E, F], [0, G]] for stacks X (K, n, n), Y (K, n, m).

    Z (m, m) is the same for the whole stack (zero when None); see ``expm_top_row``.
    """
    n, m = x.shape[-1], y.shape[-1]
    z = np.zeros((m, m)) if z is None else np.asarray(z, dtype=float)
    state_scale = balancing(np.abs(x).max(axis=0)) if state_scale is None else state_scale
    top, g = expm_top_row(np.concatenate([x, y], axis=2), z, state_scale)
    return top[:, :, :n], top[:, :, n:], g


def expm_top_row(top: np.ndarray, z: np.ndarray, state_scale: np.ndarray,
                 dt: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """([E, F] (K, n, n + m), G) with expm(dt [[X, Y], [0, Z]]) = [[E, F], [0, G]], top = [X, Y].

    Every polynomial p of M = [[X, Y], [0, Z]] is [[p(X), S], [0, p(Z)]]: the top
    rows are batched, the bottom blocks p(Z) computed once. The stack is balanced
    first by one similarity diag(D, C) (D = ``state_scale``, see ``balancing``; C,
    powers of two, scales Y's columns to 1-norms of at most one), which lowers the
    norm and so the number of squarings; any D gives the same result up to rounding.
    """
    return mpc_numerics().expm_top_row(top, z, state_scale, dt)


def balancing(envelope: np.ndarray, start: np.ndarray | None = None, floor: float = 1e-3,
              tolerance: float = 0.1, max_iterations: int = 10000) -> np.ndarray:
    """Diagonal D bringing every column sum of D^-1 |A| D near the Perron root of |A|.

    The largest column sum (the 1-norm) of D^-1 |A| D is at least rho(|A|), and
    D = 1 / w, w' |A| = rho w' (w the left Perron vector), attains it. w comes from
    power iteration from ``start`` (a previous result's 1 / D; default ones) until the column sums are within
    ``tolerance`` of each other (they bracket rho, Collatz-Wielandt). ``floor`` (relative to the largest entry)
    is added to every entry of |A| so that w is positive.
    """
    return mpc_numerics().balancing(envelope, start, floor, tolerance, max_iterations)


def balanced_norm(envelope: np.ndarray, state_scale: np.ndarray) -> float:
    """The 1-norm of D^-1 |A| D, D = diag(state_scale)."""
    return mpc_numerics().balanced_norm(envelope, state_scale)


class ZeroOrderHold:
    """Exact discretisation over ``dt`` [s] of stacks of models whose last rows are fixed.

    The rows ``split``.. of [A_k, B_k, c_k] must be the same for every k and zero in the
    columns before ``split`` (states that evolve on their own, as the UGVs' double
    integrators); they form the common block Z of ``expm_top_row``. A stack that
    does not have this structure is discretised whole (the same result, slower).
    A stack is balanced anew (from the previous balancing, a few power iterations:
    the models of one system change little) only when the previous balancing
    leaves its norm above Pade-13's bound, where it would cost a squaring. ``state_scale`` is that balancing
    (None before the first call; the controller's memory saves it).
    """

    def __init__(self, dt: float, split: int, numerics: MpcNumerics | None = None):
        self.dt, self.split = dt, split
        self.numerics = numerics or mpc_numerics()
        self.state_scale: np.ndarray | None = None

    def __call__(self, models: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(A_d, B_d, d) of the models [A_k, B_k, c_k] (K, n, n + m + 1)."""
        a_d, b_d, d, self.state_scale = self.numerics.zoh(models, self.split, self.dt, self.state_scale)
        return a_d, b_d, d


def zoh_batch(a: np.ndarray, b: np.ndarray, c: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A_d, B_d, d) of K continuous models a (K, n, n), b (K, n, m), c (K, n) over dt [s], whole."""
    return ZeroOrderHold(dt, split=a.shape[1])(np.concatenate([a, b, c[:, :, None]], axis=2))
