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
"""

from __future__ import annotations

import math

import numpy as np

_PADE13 = (64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0,
           129060195264000.0, 10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0,
           40840800.0, 960960.0, 16380.0, 182.0, 1.0)
PADE13_THETA = 5.371920351148152  # largest 1-norm for which Pade-13 is accurate to double precision


def _top_product(a_top: np.ndarray, b_top: np.ndarray, b_z: np.ndarray, n: int) -> np.ndarray:
    """Top block row of A B for block upper-triangular A, B: [A_x B_x, A_x B_y + A_y B_z]."""
    product = a_top[:, :, :n] @ b_top
    product[:, :, n:] += a_top[:, :, n:] @ b_z
    return product


def _combination(coefficients: tuple[float, ...], matrices: tuple[np.ndarray, ...]) -> np.ndarray:
    """sum_i c_i M_i, accumulated in one new array."""
    total = coefficients[0] * matrices[0]
    for coefficient, matrix in zip(coefficients[1:], matrices[1:]):
        total += coefficient * matrix
    return total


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
    b = _PADE13
    n, m = top.shape[1], top.shape[2] - top.shape[1]
    eye_x = np.eye(n)
    y_norms = (np.abs(top[:, :, n:]) / state_scale[None, :, None]).sum(axis=1).max(axis=0) * dt
    input_scale = np.exp2(-np.ceil(np.log2(np.where(y_norms > 0, y_norms, 1.0))))
    column_scale = np.concatenate([state_scale, input_scale])
    m1 = top * (dt * column_scale[None, :] / state_scale[:, None])  # S^-1 M S dt, top row
    z1 = z * (dt * input_scale[None, :] / input_scale[:, None])
    # the largest 1-norm of the stack, or a bound of it in Y's columns (scaled to norm <= 1)
    norm = max(float(np.abs(m1[:, :, :n]).sum(axis=1).max()), float((1.0 + np.abs(z1).sum(axis=0)).max()))
    squarings = max(0, math.ceil(math.log2(norm / PADE13_THETA))) if norm > PADE13_THETA else 0
    if squarings:
        m1 *= 2.0**-squarings
        z1 = z1 * 2.0**-squarings
    z2 = z1 @ z1
    z4 = z2 @ z2
    z6 = z4 @ z2
    eye_z = np.eye(m)
    m2 = _top_product(m1, m1, z1, n)
    m4 = _top_product(m2, m2, z2, n)
    m6 = _top_product(m4, m2, z2, n)
    # U = M [M^6 (b13 M^6 + b11 M^4 + b9 M^2) + b7 M^6 + b5 M^4 + b3 M^2 + b1 I]
    inner_z = b[13] * z6 + b[11] * z4 + b[9] * z2
    inner = _top_product(m6, _combination((b[13], b[11], b[9]), (m6, m4, m2)), inner_z, n)
    inner += _combination((b[7], b[5], b[3]), (m6, m4, m2))
    inner[:, :, :n] += b[1] * eye_x
    odd_z = z6 @ inner_z + b[7] * z6 + b[5] * z4 + b[3] * z2 + b[1] * eye_z
    u = _top_product(m1, inner, odd_z, n)
    u_z = z1 @ odd_z
    # V = M^6 (b12 M^6 + b10 M^4 + b8 M^2) + b6 M^6 + b4 M^4 + b2 M^2 + b0 I
    even_z = b[12] * z6 + b[10] * z4 + b[8] * z2
    v = _top_product(m6, _combination((b[12], b[10], b[8]), (m6, m4, m2)), even_z, n)
    v += _combination((b[6], b[4], b[2]), (m6, m4, m2))
    v[:, :, :n] += b[0] * eye_x
    v_z = z6 @ even_z + b[6] * z6 + b[4] * z4 + b[2] * z2 + b[0] * eye_z
    # R = (V - U)^-1 (V + U), block by block: R_z first, then the top row
    r_z = np.linalg.solve(v_z - u_z, v_z + u_z)
    numerator = v + u
    v -= u  # the denominator
    numerator[:, :, n:] -= v[:, :, n:] @ r_z
    result = np.linalg.inv(v[:, :, :n]) @ numerator  # faster than solve for these small, well-conditioned Q
    for _ in range(squarings):
        result = _top_product(result, result, r_z, n)
        r_z = r_z @ r_z
    result *= state_scale[:, None] / column_scale[None, :]  # S R S^-1, top row
    return result, r_z * (input_scale[:, None] / input_scale[None, :])


def balancing(envelope: np.ndarray, start: np.ndarray | None = None, floor: float = 1e-3,
              tolerance: float = 0.1, max_iterations: int = 200) -> np.ndarray:
    """Diagonal D bringing every column sum of D^-1 |A| D near the Perron root of |A|.

    The largest column sum (the 1-norm) of D^-1 |A| D is at least rho(|A|), and
    D = 1 / w, w' |A| = rho w' (w the left Perron vector), attains it. w comes from
    an eigendecomposition, or from power iteration from ``start`` (a previous
    result's 1 / D) until the column sums are within ``tolerance`` of each other
    (they bracket rho, Collatz-Wielandt). ``floor`` (relative to the largest entry) is added to every entry of
    |A| so that w is positive.
    """
    magnitude = np.abs(envelope)
    largest = float(magnitude.max()) if magnitude.size else 0.0
    if largest == 0.0:
        return np.ones(len(magnitude))
    positive = magnitude + floor * largest
    if start is None:  # the Perron vector directly; power iteration from ones can take hundreds of steps
        values, vectors = np.linalg.eig(positive.T)
        w = np.abs(np.real(vectors[:, np.argmax(np.real(values))]))
    else:
        w = np.asarray(start, dtype=float)
    for _ in range(max_iterations):
        column_sums = w @ positive
        ratios = column_sums / w
        if ratios.max() <= (1.0 + tolerance) * ratios.min():
            break
        w = column_sums / column_sums.max()
    return 1.0 / w


def balanced_norm(envelope: np.ndarray, state_scale: np.ndarray) -> float:
    """The 1-norm of D^-1 |A| D, D = diag(state_scale)."""
    return float((np.abs(envelope) * (state_scale[None, :] / state_scale[:, None])).sum(axis=0).max())


class ZeroOrderHold:
    """Exact discretisation over ``dt`` [s] of stacks of models whose last rows are fixed.

    The rows ``split``.. of [A_k, B_k, c_k] must be the same for every k and zero in the
    columns before ``split`` (states that evolve on their own, as the UGVs' double
    integrators); they form the common block Z of ``expm_top_row``. A stack that
    does not have this structure is discretised whole (the same result, slower).
    A stack is balanced anew (from the previous balancing, a few power iterations:
    the models of one system change little) only when the previous balancing
    leaves its norm above Pade-13's bound, where it would cost a squaring.
    """

    def __init__(self, dt: float, split: int):
        self.dt, self.split = dt, split
        self.state_scale: np.ndarray | None = None

    def __call__(self, models: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(A_d, B_d, d) of the models [A_k, B_k, c_k] (K, n, n + m + 1)."""
        split = self.split if self._has_fixed_rows(models) else models.shape[1]
        return self._discretise(models, split)

    def _has_fixed_rows(self, models: np.ndarray) -> bool:
        s = self.split
        fixed = models[:, s:, s:]
        return not np.any(models[:, s:, :s]) and bool(np.all(fixed == fixed[0]))

    def _discretise(self, models: np.ndarray, split: int):
        k, n_states = models.shape[0], models.shape[1]
        n_inputs = models.shape[2] - n_states - 1
        n_fixed = n_states - split
        z = np.zeros((n_fixed + n_inputs + 1, n_fixed + n_inputs + 1))
        z[:n_fixed] = models[0, split:, split:]
        envelope = np.abs(models[:, :split, :split]).max(axis=0) * self.dt
        previous = self.state_scale if self.state_scale is not None and len(self.state_scale) == split else None
        if previous is None or balanced_norm(envelope, previous) > PADE13_THETA:  # else no squaring saved
            self.state_scale = balancing(envelope, None if previous is None else 1.0 / previous)
        top, g = expm_top_row(models[:, :split], z, self.state_scale, self.dt)
        a_d = np.zeros((k, n_states, n_states))
        a_d[:, :split] = top[:, :, :n_states]
        a_d[:, split:, split:] = g[:n_fixed, :n_fixed]
        b_d = np.empty((k, n_states, n_inputs))
        b_d[:, :split], b_d[:, split:] = top[:, :, n_states:-1], g[:n_fixed, n_fixed:-1]
        d = np.empty((k, n_states))
        d[:, :split], d[:, split:] = top[:, :, -1], g[:n_fixed, -1]
        return a_d, b_d, d


def zoh_batch(a: np.ndarray, b: np.ndarray, c: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A_d, B_d, d) of K continuous models a (K, n, n), b (K, n, m), c (K, n) over dt [s], whole."""
    return ZeroOrderHold(dt, split=a.shape[1])(np.concatenate([a, b, c[:, :, None]], axis=2))
