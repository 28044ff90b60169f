"""Exact zero-order-hold discretisation of many linear models at once.

For dx/dt = A_k x + B_k u + c_k, u held over dt, the exact discrete model is
x+ = A_d x + B_d u + d with

    expm(dt [[A, B, c], [0, 0, 0]]) = [[A_d, B_d, d], [0, I, 0], [0, 0, 1]].

``expm_augmented`` is the scaling-and-squaring Pade-13 method of Higham (2005,
SIAM J. Matrix Anal. Appl. 26(4)), the one scipy.linalg.expm uses, run on a
stack of matrices with one scaling for the whole stack (a horizon of 15 models
costs a few batched BLAS products instead of 15 separate calls), and on the top
block row only (the zero rows below never enter a product).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg

_PADE13 = (64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0,
           129060195264000.0, 10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0,
           40840800.0, 960960.0, 16380.0, 182.0, 1.0)
_THETA13 = 5.371920351148152  # largest 1-norm for which Pade-13 is accurate to double precision


def expm_augmented(x: np.ndarray, y: np.ndarray, state_scale: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(E, F) with expm([[X, Y], [0, 0]]) = [[E, F], [0, I]] for stacks X (K, n, n), Y (K, n, m).

    Pade-13 with scaling and squaring on the top block row only: every
    polynomial p of M = [[X, Y], [0, 0]] is [[p(X), q(X) Y], [0, p(0) I]], and a
    product's top row is P_x @ Q_top + [0, P_y q22]. The stack is balanced first
    by one exact similarity diag(D, C) (powers of two; D = ``state_scale``, by
    default ``balancing`` of the stack, C scaling Y's columns), which lowers the
    norm and so the number of squarings; any D gives the same result.
    """
    b = _PADE13
    n = x.shape[-1]
    envelope = np.abs(x).max(axis=0)
    state_scale = balancing(envelope) if state_scale is None else state_scale
    xb = x * (state_scale[None, None, :] / state_scale[None, :, None])
    yb = y / state_scale[None, :, None]
    column_norms = np.abs(yb).sum(axis=1).max(axis=0)
    input_scale = np.exp2(-np.ceil(np.log2(np.where(column_norms > 0, column_norms, 1.0))))
    yb = yb * input_scale[None, None, :]
    # an upper bound of the stack's 1-norm (Y's columns are scaled to norm <= 1)
    norm = max(float((envelope * (state_scale[None, :] / state_scale[:, None])).sum(axis=0).max()), 1.0)
    squarings = max(0, math.ceil(math.log2(norm / _THETA13))) if norm > _THETA13 else 0
    m1 = np.concatenate([xb, yb], axis=2) / 2.0**squarings  # top row of M / 2^s
    x1 = m1[:, :, :n]
    identity = np.zeros_like(m1)
    identity[:, :, :n] = np.eye(n)
    m2 = x1 @ m1
    m4 = m2[:, :, :n] @ m2
    m6 = m4[:, :, :n] @ m2
    x6 = m6[:, :, :n]
    inner = x6 @ (b[13] * m6 + b[11] * m4 + b[9] * m2) + b[7] * m6 + b[5] * m4 + b[3] * m2 + b[1] * identity
    u = x1 @ inner
    u[:, :, n:] += b[1] * m1[:, :, n:]  # the product's [0, P_y q22] term, q22 = b1
    v = x6 @ (b[12] * m6 + b[10] * m4 + b[8] * m2) + b[6] * m6 + b[4] * m4 + b[2] * m2 + b[0] * identity
    rhs = np.concatenate([v[:, :, :n] + u[:, :, :n], 2.0 * u[:, :, n:]], axis=2)
    top = np.linalg.solve(v[:, :, :n] - u[:, :, :n], rhs)
    for _ in range(squarings):
        squared = top[:, :, :n] @ top
        squared[:, :, n:] += top[:, :, n:]
        top = squared
    e = top[:, :, :n] * (state_scale[None, :, None] / state_scale[None, None, :])
    f = top[:, :, n:] * (state_scale[None, :, None] / input_scale[None, None, :])
    return e, f


def balancing(envelope: np.ndarray) -> np.ndarray:
    """Diagonal D (powers of two) making D^-1 A D better balanced (scipy.linalg.matrix_balance)."""
    _, (scale, _) = scipy.linalg.matrix_balance(envelope, permute=False, separate=True)
    return scale


def zoh_batch(a: np.ndarray, b: np.ndarray, c: np.ndarray, dt: float,
              state_scale: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A_d, B_d, d) of K continuous models a (K, n, n), b (K, n, m), c (K, n) over dt [s].

    ``state_scale``: the balancing of expm_augmented (computed when None).
    """
    e, f = expm_augmented(a * dt, np.concatenate([b, c[:, :, None]], axis=2) * dt, state_scale)
    return e, f[:, :, :-1], f[:, :, -1]
