"""Lagrangian mechanics in generalised coordinates, built symbolically.

For kinetic energy T(q, dq) and generalised forces Q (all applied forces,
conservative ones included, mapped by Q = sum_k J_k^T F_k), Lagrange's
equations d/dt(dT/d dq) - dT/dq = Q give

    M(q) ddq = b(q, dq),   M = d^2T/d dq^2,
    b = Q + dT/dq - (d(dT/d dq)/dq) dq.
"""

from __future__ import annotations

import casadi as ca


def generalized_force(point: ca.SX, force: ca.SX, q: ca.SX) -> ca.SX:
    """Q = (d point / d q)^T force for a force [N] acting at ``point`` [m]."""
    return ca.jtimes(point, q, force, True)


def lagrange_equations(kinetic: ca.SX, q: ca.SX, dq: ca.SX, forces: ca.SX) -> tuple[ca.SX, ca.SX]:
    """Return (M, b) such that M ddq = b for kinetic energy ``kinetic`` [J]."""
    momentum = ca.gradient(kinetic, dq)
    mass_matrix = ca.jacobian(momentum, dq)
    rhs = forces + ca.gradient(kinetic, q) - ca.jtimes(momentum, q, dq)
    return mass_matrix, rhs


def constrained_accelerations(
    mass_matrix: ca.SX, rhs: ca.SX, constraint_jacobian: ca.SX, constraint_bias: ca.SX
) -> tuple[ca.SX, ca.SX]:
    """Solve M ddq = b + G^T lam subject to G ddq = c.

    Returns (ddq, lam) with lam = (G M^-1 G^T)^-1 (c - G M^-1 b).
    """
    minv_b = ca.solve(mass_matrix, rhs)
    minv_gt = ca.solve(mass_matrix, constraint_jacobian.T)
    schur = constraint_jacobian @ minv_gt
    lam = ca.solve(schur, constraint_bias - constraint_jacobian @ minv_b)
    return minv_b + minv_gt @ lam, lam
