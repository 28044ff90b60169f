"""The MPC's numerical building blocks: compiled functions, exact discretisation, the condensed QP."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
import scipy.linalg

from cosim.errors import ParameterError
from cosim.mpc.codegen import DenseCall, compiled, densified
from cosim.mpc.controller import MpcController, MpcSettings, _QpStage
from cosim.mpc.discretise import expm_augmented, zoh_batch
from cosim.parameters import PlantParams, UgvParams

from .test_mpc import rest_state  # noqa: F401  (fixture)


def _small_function() -> ca.Function:
    x, u = ca.SX.sym("x", 3), ca.SX.sym("u", 2)
    f = ca.vertcat(ca.sin(x[0]) * u[0], x[1] ** 2 - u[1], ca.exp(-x[2]))
    return densified(ca.Function("codegen_check", [x, u], [f, ca.jacobian(f, x)]))


def test_compiled_function_matches_the_virtual_machine_and_is_cached(tmp_path):
    fn = _small_function()
    first, report = compiled(fn, tmp_path)
    if report.library is None:
        pytest.skip(f"no C compiler here: {report.reason}")
    assert report.built
    _, second = compiled(fn, tmp_path)
    assert second.library == report.library and not second.built  # reused, not rebuilt
    x, u = np.array([0.3, -1.2, 2.0]), np.array([1.5, 0.25])
    for a, b in zip(first(x, u), fn(x, u)):
        assert np.abs(np.asarray(a) - np.asarray(b)).max() < 1e-14


def test_without_a_compiler_the_function_is_kept_and_the_reason_given(tmp_path, monkeypatch):
    monkeypatch.setenv("CC", "no-such-compiler-here")
    fn = _small_function()
    result, report = compiled(fn, tmp_path)
    assert result is fn and report.library is None
    assert "no-such-compiler-here" in report.reason


def test_dense_call_returns_what_casadi_returns_and_repeats_columns():
    fn = _small_function().map(4)
    call = DenseCall(fn)
    x = np.random.default_rng(0).normal(size=(3, 4))
    u = np.array([0.5, 2.0])  # one column, repeated over the map as casadi does
    for a, b in zip(call(x, u), fn(x, np.tile(u[:, None], (1, 4)))):
        assert a.shape == b.shape and np.abs(a - np.asarray(b)).max() < 1e-15


@pytest.mark.parametrize("scale", [1e-3, 0.3, 2.0, 12.0])
def test_augmented_exponential_matches_scipy(scale):
    rng = np.random.default_rng(int(scale * 1000))
    x = rng.normal(size=(5, 7, 7)) * scale
    x[:, :, 2] *= 40.0  # one badly scaled column, as the pendulum angles give
    y = rng.normal(size=(5, 7, 3)) * 30.0
    e, f = expm_augmented(x, y)
    for k in range(5):
        m = np.zeros((10, 10))
        m[:7, :7], m[:7, 7:] = x[k], y[k]
        expected = scipy.linalg.expm(m)
        assert np.abs(e[k] - expected[:7, :7]).max() <= 1e-11 * np.abs(expected[:7, :7]).max()
        assert np.abs(f[k] - expected[:7, 7:]).max() <= 1e-11 * np.abs(expected[:7, 7:]).max()


def test_zero_order_hold_of_a_double_integrator_is_exact():
    """x = [p, v], dv/dt = u + c: p+ = p + v dt + (u + c) dt^2/2, v+ = v + (u + c) dt."""
    dt = 0.7
    a = np.array([[[0.0, 1.0], [0.0, 0.0]]])
    b = np.array([[[0.0], [1.0]]])
    c = np.array([[0.0, -9.81]])
    a_d, b_d, d = zoh_batch(a, b, c, dt)
    assert np.allclose(a_d[0], [[1.0, dt], [0.0, 1.0]], atol=1e-15)
    assert np.allclose(b_d[0, :, 0], [dt**2 / 2, dt], atol=1e-15)
    assert np.allclose(d[0], [-9.81 * dt**2 / 2, -9.81 * dt], atol=1e-14)


def test_condensed_qp_solution_equals_the_sparse_problem_solved_by_ipopt(rest_state):  # noqa: F811
    """The condensed QP (states eliminated, speed rows added lazily) against the same QP in
    its sparse multiple-shooting form (states as variables), built here from the stage models
    with casadi.Opti and solved by IPOPT."""
    x_full, _, _ = rest_state
    controller = MpcController(PlantParams(), UgvParams(), MpcSettings(solver="ltv", max_speed=0.05))
    s, n, N = controller.settings, controller.n, controller.settings.horizon
    refs = np.zeros((N, 5))
    refs[:, 0:3] = [0.3, -0.2, 0.5]
    z0 = controller.reduce(x_full)
    t_prev = controller._static_tensions(x_full)
    stage = _QpStage(controller, z0, refs, t_prev, np.zeros(3))
    u_nom, x_nom = controller._nominal(z0, t_prev, np.zeros(3))
    u_qp, _, message = stage.solve(u_nom, x_nom, None)
    assert u_qp is not None, message

    a_d, b_d, d, (y, yx, k, kx) = stage._stage_models(u_nom, x_nom, None)
    opti = ca.Opti()
    xs, us = opti.variable(controller.n_x, N), opti.variable(controller.n_u, N)
    w_y, w_u = stage.k.output_weights, stage.k.input_weights[:controller.n_u]
    cost, previous = 0, np.r_[t_prev, controller.committed]
    for j in range(N):
        start = z0 if j == 0 else xs[:, j - 1]
        opti.subject_to(xs[:, j] == a_d[j] @ start + b_d[j] @ us[:, j] + d[j])
        y_j = y[j] + yx[j] @ (xs[:, j] - x_nom[j])
        cost += ca.sumsqr(w_y * (refs[j] - y_j))
        cost += ca.sumsqr(w_u * (us[:, j] - (previous if j == 0 else us[:, j - 1])))
        opti.subject_to(k[j] + kx[j] @ (xs[:, j] - x_nom[j]) == stage.lengths_sq)
        opti.subject_to(opti.bounded(-s.max_speed, xs[stage.k.speed_index, j], s.max_speed))
        opti.subject_to(us[0:n, j] >= s.min_tension)
        opti.subject_to(opti.bounded(-0.1, us[n:, j], 0.1))
    opti.subject_to(us[n:, 0] == controller.committed)
    opti.minimize(cost)
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "tol": 1e-12, "sb": "yes"})
    solution = opti.solve()
    sparse = np.asarray(solution.value(us)).T
    _, gamma, offset = stage.build(u_nom, x_nom, None)
    states_qp = gamma @ u_qp.ravel() + offset
    cost_qp = float(ca.Function("cost", [us, xs], [cost])(u_qp.T, states_qp.T))
    # the objective is flat in some directions: compare it tightly, the inputs loosely (1 % of a_max)
    assert cost_qp == pytest.approx(float(solution.value(cost)), rel=1e-6)
    assert np.abs(sparse - u_qp).max() < 1e-3
    speeds = np.asarray(opti.value(xs))[stage.k.speed_index]
    assert np.abs(speeds).max() == pytest.approx(s.max_speed, abs=1e-6)  # the speed bounds were active


def test_settings_name_a_bad_qp_solver():
    with pytest.raises(ParameterError, match="qp_solver = 'cplex'"):
        MpcSettings(qp_solver="cplex")
