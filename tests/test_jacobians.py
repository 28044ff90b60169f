"""The symbolic Jacobians of the plant and UGV models against central finite differences."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from cosim.equilibrium import ugv_inputs_at_rest
from cosim.parameters import UgvParams
from cosim.ugv import UgvModel


def finite_difference_jacobian(f, z: np.ndarray, h: float = 1e-6) -> np.ndarray:
    columns = []
    for k in range(z.size):
        dz = np.zeros_like(z)
        dz[k] = h
        columns.append((f(z + dz) - f(z - dz)) / (2 * h))
    return np.column_stack(columns)


def moving_state(solver, ring) -> tuple[np.ndarray, np.ndarray]:
    """A hanging state with every velocity non-zero, tethers still taut (away from the kinks)."""
    x = solver.solve(ring).x.copy()
    rng = np.random.default_rng(7)
    x[0:9] += rng.normal(scale=[2e-4, 2e-4, 2e-4, 1e-3, 1e-3, 1e-3, 0.05, 0.05, 0.0])
    x[9:18] = rng.normal(scale=0.02, size=9)
    ugv = ugv_inputs_at_rest(ring) + np.tile([0, 0, 0.01, -0.02, 0.05, 0.03], 3)
    return x, ugv


@pytest.mark.parametrize("solver_name", ["elastic_solver", "rigid_solver"])
def test_plant_jacobian_matches_finite_differences(request, solver_name, hanging_ring):
    solver = request.getfixturevalue(solver_name)
    rhs = solver.model.rhs
    x, ugv = moving_state(solver, hanging_ring)
    wind = np.array([0.3, -0.1, 0.05])
    xs, us = ca.SX.sym("x", 18), ca.SX.sym("u", ugv.size)
    jac = ca.Function("j", [xs, us], [ca.jacobian(rhs(xs, us, wind), ca.vertcat(xs, us))])
    symbolic = np.asarray(jac(x, ugv))

    def f(z):
        return np.asarray(rhs(z[:18], z[18:], wind)).ravel()

    numeric = finite_difference_jacobian(f, np.concatenate([x, ugv]))
    scale = np.abs(symbolic).max()
    assert np.abs(symbolic - numeric).max() < 1e-6 * scale


def test_ugv_wheel_speed_jacobian_matches_finite_differences():
    model = UgvModel(UgvParams())
    x0 = np.array([0.3, -0.2, 0.7, 0.1, -0.05, 0.2])
    xs = ca.SX.sym("x", 6)
    symbolic = np.asarray(ca.Function("j", [xs], [ca.jacobian(model.wheel_speeds(xs), xs)])(x0))
    numeric = finite_difference_jacobian(lambda z: np.asarray(model.wheel_speeds(z)).ravel(), x0)
    assert np.abs(symbolic - numeric).max() < 1e-7
