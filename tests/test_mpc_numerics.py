"""The MPC's numerical building blocks: compiled functions, exact discretisation, the condensed QP."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
import scipy.linalg

from cosim.errors import ParameterError
from cosim.mpc.codegen import DenseCall, compiled, densified
from cosim.mpc.qp import eliminate_tensions
from cosim.mpc.controller import MpcController, MpcSettings
from cosim.mpc.numerics import mpc_numerics
from cosim.mpc.discretise import PADE13_THETA, ZeroOrderHold, balanced_norm, balancing, expm_augmented, zoh_batch
from cosim.mpc.parametric import parameter_vector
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
@pytest.mark.parametrize("common_block", [False, True])
def test_augmented_exponential_matches_scipy(scale, common_block):
    """expm([[X_k, Y_k], [0, Z]]) for a stack, against scipy.linalg.expm of each whole matrix."""
    rng = np.random.default_rng(int(scale * 1000))
    x = rng.normal(size=(5, 7, 7)) * scale
    x[:, :, 2] *= 40.0  # one badly scaled column, as the pendulum angles give
    y = rng.normal(size=(5, 7, 3)) * 30.0
    z = np.triu(rng.normal(size=(3, 3)), k=1) * scale if common_block else None
    e, f, g = expm_augmented(x, y, z)
    for k in range(5):
        m = np.zeros((10, 10))
        m[:7, :7], m[:7, 7:] = x[k], y[k]
        if z is not None:
            m[7:, 7:] = z
        expected = scipy.linalg.expm(m)
        assert np.abs(e[k] - expected[:7, :7]).max() <= 1e-11 * np.abs(expected[:7, :7]).max()
        assert np.abs(f[k] - expected[:7, 7:]).max() <= 1e-11 * np.abs(expected[:7, 7:]).max()
    bottom = scipy.linalg.expm(np.zeros((3, 3)) if z is None else z)  # the bottom block of any of them
    assert np.abs(g - bottom).max() <= 1e-13 * np.abs(bottom).max()


def _models_with_integrators(rng: np.random.Generator, stages: int) -> np.ndarray:
    """[A, B, c] of 4 coupled states driven by a double integrator (p, v; dv/dt = u_1)."""
    models = np.zeros((stages, 6, 6 + 2 + 1))
    models[:, :4, :4] = rng.normal(size=(stages, 4, 4))
    models[:, :4, 4] = rng.normal(size=stages)[:, None]  # the integrator's position acts on them
    models[:, :4, 6:] = rng.normal(size=(stages, 4, 3))
    models[:, 4, 5] = models[:, 5, 6] = 1.0  # dp/dt = v, dv/dt = u_1
    return models


def test_zero_order_hold_with_fixed_rows_equals_the_whole_discretisation():
    models = _models_with_integrators(np.random.default_rng(3), 4)
    a_d, b_d, d = ZeroOrderHold(0.8, split=4)(models)
    whole = zoh_batch(models[:, :, :6], models[:, :, 6:8], models[:, :, 8], 0.8)
    for ours, expected in zip((a_d, b_d, d), whole):
        assert np.abs(ours - expected).max() <= 1e-12 * np.abs(expected).max()


def test_zero_order_hold_discretises_whole_stacks_whose_fixed_rows_differ():
    models = _models_with_integrators(np.random.default_rng(4), 3)
    models[1, 5, 6] = 2.0  # the integrator's gain differs in one model: the rows are not common
    a_d, b_d, d = ZeroOrderHold(0.5, split=4)(models)
    for k in range(3):
        m = np.zeros((9, 9))
        m[:6] = models[k] * 0.5
        expected = scipy.linalg.expm(m)
        assert np.abs(a_d[k] - expected[:6, :6]).max() <= 1e-12 * np.abs(expected).max()
        assert np.abs(b_d[k] - expected[:6, 6:8]).max() <= 1e-12 * np.abs(expected).max()
        assert np.abs(d[k] - expected[:6, 8]).max() <= 1e-12 * np.abs(expected).max()


def test_balancing_brings_the_norm_to_the_perron_root():
    """min over diagonal D of |D^-1 A D|_1 is rho(|A|) (Perron-Frobenius): balancing attains it."""
    rng = np.random.default_rng(5)
    magnitude = np.abs(rng.normal(size=(8, 8))) * np.logspace(-2, 2, 8)[None, :]  # badly scaled columns
    rho = float(np.abs(np.linalg.eigvals(magnitude)).max())
    assert balanced_norm(magnitude, np.ones(8)) > 3 * rho
    assert rho <= balanced_norm(magnitude, balancing(magnitude, floor=1e-9, tolerance=1e-6)) <= 1.001 * rho


def test_the_paper_model_is_exponentiated_without_squaring(rest_state):  # noqa: F811
    """At the paper's start the balanced 1-norm of the 15 balloon blocks is below Pade-13's bound."""
    x_full, _, _ = rest_state
    controller = MpcController(PlantParams(), UgvParams(), MpcSettings())
    core = controller.core
    z0 = controller.reduce(x_full)
    t_prev = core.static_balance(x_full, np.zeros(3))[0]
    u_nom, x_nom = core.nominal(z0, t_prev, np.zeros(3))
    core.hold_formation(x_full)
    core.plan(z0, t_prev, np.zeros((15, 5)), np.zeros(3), u_nom, x_nom)
    scale = controller.balancing()[1]
    points, inputs = np.vstack([z0, x_nom]), np.vstack([u_nom, u_nom[-1:]])
    models = linearisation(controller, points, inputs)[0][:15]
    split = controller.split
    envelope = np.abs(models[:, :split, :split]).max(axis=0) * controller.settings.sample_time
    assert len(scale) == split and balanced_norm(envelope, scale) < PADE13_THETA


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


def linearisation(controller: MpcController, points: np.ndarray, inputs: np.ndarray) -> list[np.ndarray]:
    """mpc_linear (MpcController.model_functions) at every point under the inputs, no wind, stacked per point:
    [A, B, c], y, dy/dx, K, dK/dx."""
    linear = controller.model_functions()[0]
    call = DenseCall(linear.map(len(points)))
    return call.stacked(len(points), points.T, inputs.T, np.zeros(3), parameter_vector(controller.plant))


def stage_models(controller: MpcController, z0, u_nom, x_nom):
    """The stage models of the sparse form, from the controller's linearisation and zero-order holds (their
    balancing as the solve left it): (A_d, B_d, d) of the N intervals and y, dy/dx, K, dK/dx at x_1..x_N."""
    N = controller.settings.horizon
    points, inputs = np.vstack([z0, x_nom]), np.vstack([u_nom, u_nom[-1:]])
    models, y, yx, k, kx = linearisation(controller, points, inputs)
    first = ZeroOrderHold(controller.settings.latency, controller.split)(models[:1])
    rest = ZeroOrderHold(controller.settings.sample_time, controller.split)(models[1:N])
    a_d, b_d, d = (np.concatenate(parts) for parts in zip(first, rest))
    return a_d, b_d, d, (y[1:, 0], yx[1:], k[1:, 0], kx[1:])


@pytest.mark.parametrize("bound", ["speed", "tension"])
def test_condensed_qp_solution_equals_the_sparse_problem_solved_by_ipopt(rest_state, bound):  # noqa: F811
    """The reduced QP (tensions and states eliminated, tension and speed rows added lazily)
    against the same QP in its sparse multiple-shooting form (states and tensions as
    variables, taut tethers as equalities), built here from the stage models with
    casadi.Opti and solved by IPOPT; once with a speed bound active, once a tension bound."""
    x_full, _, _ = rest_state
    options = {"max_speed": 0.05} if bound == "speed" else {"min_tension": 4.9}  # rest tensions about 4.7 N
    controller = MpcController(PlantParams(), UgvParams(), MpcSettings(formulation="ltv", **options))
    s, n, N = controller.settings, controller.n, controller.settings.horizon
    refs = np.zeros((N, 5))
    refs[:, 0:3] = [0.3, -0.2, 0.5]
    core = controller.core
    z0 = controller.reduce(x_full)
    t_prev = core.static_balance(x_full, np.zeros(3))[0]
    core.hold_formation(x_full)  # the formation, heading and rest terms
    cost_rows, cost_targets = core.state_cost()
    u_nom, x_nom = core.nominal(z0, t_prev, np.zeros(3))
    u_qp, states_qp, message, lengths_sq = core.plan(z0, t_prev, refs, np.zeros(3), u_nom, x_nom)
    assert u_qp is not None, message

    a_d, b_d, d, (y, yx, k, kx) = stage_models(controller, z0, u_nom, x_nom)
    opti = ca.Opti()
    xs, us = opti.variable(controller.n_x, N), opti.variable(controller.n_u, N)
    w_y = np.r_[[s.weight_position / s.position_scale] * 3, [s.weight_swing_rate / s.swing_rate_scale] * 2]
    w_u = np.r_[[s.weight_tension_change / s.tension_scale] * n, [s.weight_accel_change / s.accel_scale] * 2 * n]
    cost, previous = 0, np.r_[t_prev, controller.committed]
    for j in range(N):
        start = z0 if j == 0 else xs[:, j - 1]
        opti.subject_to(xs[:, j] == a_d[j] @ start + b_d[j] @ us[:, j] + d[j])
        y_j = y[j] + yx[j] @ (xs[:, j] - x_nom[j])
        cost += ca.sumsqr(w_y * (refs[j] - y_j))
        cost += ca.sumsqr(w_u * (us[:, j] - (previous if j == 0 else us[:, j - 1])))
        cost += ca.sumsqr(cost_rows @ xs[:, j] - cost_targets)
        opti.subject_to(k[j] + kx[j] @ (xs[:, j] - x_nom[j]) == lengths_sq)
        if j:  # x_1 and T_0 follow from the committed command: no decision changes them
            opti.subject_to(opti.bounded(-s.max_speed, xs[controller.qp_constants.speed_index, j], s.max_speed))
            opti.subject_to(us[0:n, j] >= s.min_tension)
        opti.subject_to(opti.bounded(-0.1, us[n:, j], 0.1))
    opti.subject_to(us[n:, 0] == controller.committed)
    opti.minimize(cost)
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "tol": 1e-12, "sb": "yes"})
    solution = opti.solve()
    sparse = np.asarray(solution.value(us)).T
    cost_qp = float(ca.Function("cost", [us, xs], [cost])(u_qp.T, states_qp.T))
    # the objective is flat in some directions: compare it tightly, the inputs loosely (1 % of a_max)
    assert cost_qp == pytest.approx(float(solution.value(cost)), rel=1e-6)
    assert np.abs(sparse - u_qp).max() < 1e-3
    if bound == "speed":
        speeds = np.asarray(opti.value(xs))[controller.qp_constants.speed_index]
        assert np.abs(speeds).max() == pytest.approx(s.max_speed, abs=1e-6)  # a speed bound was active
    else:
        assert sparse[1:, 0:n].min() == pytest.approx(s.min_tension, abs=1e-6)  # a tension bound was active


def test_settings_name_a_bad_qp_solver():
    with pytest.raises(ParameterError, match="qp_solver = 'cplex'"):
        MpcSettings(qp_solver="cplex")


def test_implicit_jacobians_equal_differentiating_the_solve(rest_state):  # noqa: F811
    """PredictionModel.linearised (implicit function theorem on M ddq = b) against casadi's
    Jacobian of the ODE itself, at the paper's start moved off equilibrium."""
    x_full, _, _ = rest_state
    model = MpcController(PlantParams(), UgvParams(), MpcSettings(code_generation=False)).model
    x, u, wind = ca.SX.sym("x", model.n_x), ca.SX.sym("u", model.n_u), ca.SX.sym("wind", 3)
    xdot = model.ode(x, u, wind)
    direct = ca.Function("direct", [x, u, wind], [ca.jacobian(xdot, x), ca.jacobian(xdot, u)])
    rng = np.random.default_rng(6)
    point = np.asarray(x_full, dtype=float) + rng.normal(size=model.n_x) * 0.05
    inputs = np.r_[[4.0, 5.0, 6.0], rng.normal(size=9) * 0.05]
    gust = np.array([1.0, -0.5, 0.2])
    _, a_implicit, b_implicit = model.linearised(point, inputs, gust)
    a_direct, b_direct = direct(point, inputs, gust)
    for ours, expected in ((a_implicit, a_direct), (b_implicit, b_direct)):
        ours, expected = np.asarray(ours), np.asarray(expected)
        assert np.abs(ours - expected).max() <= 1e-12 * np.abs(expected).max()


def test_settings_refuse_a_negative_step_damping():
    with pytest.raises(ParameterError, match="step_damping"):
        MpcSettings(step_damping=-0.1)


@pytest.mark.parametrize("horizon", [1, 2])
@pytest.mark.parametrize("formulation", ["ltv", "nmpc"])
def test_short_horizons_solve(rest_state, horizon, formulation):  # noqa: F811
    """Horizon 1 leaves no free acceleration (a_0 is committed): the command is zero, not an error."""
    x_full, _, _ = rest_state
    controller = MpcController(PlantParams(), UgvParams(), MpcSettings(formulation=formulation, horizon=horizon,
                                                                       code_generation=False))
    result = controller.solve(x_full, np.tile([0.1, 0.0, 0.5], (horizon, 1)))
    assert result.status == 0, result.message
    assert np.all(np.isfinite(result.accelerations))
    assert (np.abs(result.accelerations).max() == 0.0) == (horizon == 1)


def test_eliminated_tensions_keep_the_taut_equalities_for_any_state_and_acceleration():
    """T_k = F x + J a + t substituted: C_k x_{k+1} = h_k whatever x_k and a_k, and
    x_{k+1} = A~ x + B~ a + d~ equals the stage model with those tensions."""
    rng = np.random.default_rng(7)
    stages, nx, n_t, n_a = 4, 6, 2, 3
    a_d, b_d = rng.normal(size=(stages, nx, nx)), rng.normal(size=(stages, nx, n_t + n_a))
    d, c = rng.normal(size=(stages, nx)), rng.normal(size=(stages, n_t, nx))
    h = rng.normal(size=(stages, n_t))
    elim = eliminate_tensions(a_d, b_d, d, c, h, n_t)
    for k in range(stages):
        x, a = rng.normal(size=nx), rng.normal(size=n_a)
        tensions = elim.tension_state[k] @ x + elim.tension_accel[k] @ a + elim.tension_offset[k]
        following = a_d[k] @ x + b_d[k] @ np.r_[tensions, a] + d[k]
        assert np.abs(c[k] @ following - h[k]).max() < 1e-10
        assert np.abs(elim.a[k] @ x + elim.b[k] @ a + elim.d[k] - following).max() < 1e-10


def test_condensed_prediction_equals_the_stage_by_stage_simulation():
    """x_k = G_k U + c_k (csrc/mpc_numerics.c) against x_{k+1} = A_k x_k + B_k u_k + d_k stepped in numpy."""
    from cosim.mpc.qp import condense

    rng = np.random.default_rng(11)
    stages, nx, nu = 5, 4, 2
    a, b, d, x0 = (rng.normal(size=(stages, nx, nx)), rng.normal(size=(stages, nx, nu)), rng.normal(size=(stages, nx)),
                   rng.normal(size=nx))
    g, c = condense(a, b, d, x0)
    for _ in range(3):
        u = rng.normal(size=(stages, nu))
        x = x0.copy()
        for k in range(stages):
            x = a[k] @ x + b[k] @ u[k] + d[k]
            assert np.abs(g[k + 1] @ u.ravel() + c[k + 1] - x).max() < 1e-10 * (1.0 + np.abs(x).max())
    assert np.all(g[0] == 0.0) and np.all(c[0] == x0)


def test_a_slack_tether_carries_no_tension_and_a_singular_system_is_an_error():
    """A tether marked slack has T = 0 whatever the state; a taut system whose tensions change no tether length
    (C B_T = 0, rigid) raises numpy.linalg.LinAlgError as numpy's solver would."""
    rng = np.random.default_rng(12)
    stages, nx, n_t, n_a = 3, 6, 2, 2
    a_d, b_d = rng.normal(size=(stages, nx, nx)), rng.normal(size=(stages, nx, n_t + n_a))
    d, c, h = rng.normal(size=(stages, nx)), rng.normal(size=(stages, n_t, nx)), rng.normal(size=(stages, n_t))
    slack = np.zeros((stages, n_t), dtype=bool)
    slack[1, 0] = True
    elim = eliminate_tensions(a_d, b_d, d, c, h, n_t, slack=slack)
    x, acc = rng.normal(size=nx), rng.normal(size=n_a)
    assert elim.tension_state[1, 0] @ x + elim.tension_accel[1, 0] @ acc + elim.tension_offset[1, 0] == 0.0
    tensions = elim.tension_state[1] @ x + elim.tension_accel[1] @ acc + elim.tension_offset[1]
    following = a_d[1] @ x + b_d[1] @ np.r_[tensions, acc] + d[1]
    assert abs(c[1, 1] @ following - h[1, 1]) < 1e-10  # the other tether still taut
    b_d[:, :, :n_t] = 0.0
    with pytest.raises(np.linalg.LinAlgError):
        eliminate_tensions(a_d, b_d, d, c, h, n_t)


def _random_qp(rng: np.random.Generator, n: int = 6, rows: int = 4):
    root = rng.normal(size=(n, n))
    return root @ root.T + n * np.eye(n), rng.normal(size=n), rng.normal(size=(rows, n))


def test_daqp_from_its_c_sources_solves_a_qp_as_osqp_does():
    """min 0.5 w'Hw + f'w with bounds and general rows: the compiled DAQP (csrc/daqp) against OSQP, an ADMM
    solver, run to 1e-10; some rows active at the optimum."""
    import osqp
    import scipy.sparse as sp

    from cosim.mpc.numerics import mpc_numerics

    rng = np.random.default_rng(13)
    hessian, gradient, rows = _random_qp(rng)
    n = len(gradient)
    gradient *= 10.0  # the unconstrained optimum outside the box: bounds and rows bind
    upper, lower = np.r_[np.full(n, 0.5), np.full(4, 0.3)], np.r_[np.full(n, -0.5), np.full(4, -0.3)]
    w, flag, iterations = mpc_numerics().qp_solve(hessian, gradient, rows, upper, lower, np.zeros(n + 4))
    solver = osqp.OSQP()
    solver.setup(P=sp.triu(sp.csc_matrix(hessian), format="csc"), q=gradient, A=sp.csc_matrix(np.vstack([np.eye(n), rows])),
                 l=lower, u=upper, verbose=False, eps_abs=1e-10, eps_rel=1e-10, max_iter=200000, polishing=True)
    expected = solver.solve(raise_error=True).x
    assert flag == 1 and iterations > 1
    assert np.abs(w - expected).max() < 1e-7
    values = np.r_[w, rows @ w]
    assert np.any(np.isclose(values, upper, atol=1e-9) | np.isclose(values, lower, atol=1e-9))


def test_daqp_soft_rows_give_the_plan_nearest_to_an_infeasible_pair():
    """Two soft rows that no w keeps (w_0 >= 1 and w_0 <= -1): flag 2, and w_0 between them; hard, no solution."""
    from cosim.mpc.numerics import mpc_numerics

    rng = np.random.default_rng(14)
    hessian, gradient, _ = _random_qp(rng, n=3)
    rows = np.array([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    upper, lower = np.r_[np.full(3, 5.0), 1e30, -1.0], np.r_[np.full(3, -5.0), 1.0, -1e30]
    soft = np.r_[np.zeros(3), 8, 8]
    w, flag, _ = mpc_numerics().qp_solve(hessian, gradient, rows, upper, lower, soft)
    assert flag == 2 and -1.0 <= w[0] <= 1.0
    _, hard_flag, _ = mpc_numerics().qp_solve(hessian, gradient, rows, upper, lower, np.zeros(5))
    assert hard_flag < 0


@pytest.mark.parametrize("shape, rank", [((16, 9), 9), ((16, 9), 5), ((8, 3), 3), ((8, 12), 6), ((8, 9), 8)])
def test_least_squares_by_jacobi_equals_numpys(shape, rank):
    """The C least squares (one-sided Jacobi; the observer's step and the static balance) against numpy's
    (LAPACK's SVD): the minimum-norm solution, tall and wide, full rank and rank deficient, with the
    observer's cut-off (1e-2) between a kept and a dropped singular value; and P = I - A A^+."""
    numerics = mpc_numerics()
    rng = np.random.default_rng(sum(shape) + rank)
    m, n = shape
    u, _ = np.linalg.qr(rng.normal(size=(m, m)))
    v, _ = np.linalg.qr(rng.normal(size=(n, n)))
    singular = np.r_[np.logspace(0, -1.5, rank), np.zeros(min(m, n) - rank)]  # 1 .. 0.03, then zeros
    singular[rank - 1] = 1e-3 if rank > 2 else singular[rank - 1]  # one value under the observer's cut-off
    a = (u[:, :min(m, n)] * singular) @ v[:, :min(m, n)].T
    b = rng.normal(size=m)
    for rcond in (1e-2, 1e-12):
        expected = np.linalg.lstsq(a, b, rcond=rcond)[0]
        assert np.abs(numerics.lstsq(a, b, rcond) - expected).max() <= 1e-9 * (1.0 + np.abs(expected).max())
    projector = numerics.untaken_projector(a, 1e-12)
    assert np.abs(projector - (np.eye(m) - a @ np.linalg.pinv(a, rcond=1e-12))).max() < 1e-10


def test_the_avx2_copy_of_the_hot_loops_gives_the_bits_of_the_portable_build(tmp_path):
    """csrc/mpc_numerics.c's COSIM_HOT loops (a second copy for AVX2, picked when the library loads; the products'
    sums in vector registers) against a build of plain C loops without that copy (-DCOSIM_PORTABLE): the
    discretisation, the elimination and the condensing of models of the MPC's sizes (16 coupled states, 21
    integrator states, 9 inputs, 14 stages) agree to the bit."""
    import ctypes
    import platform
    import subprocess
    from dataclasses import replace

    from cosim.clib import c_compiler
    from cosim.mpc.codegen import cache_dir
    from cosim.mpc.numerics import MPC_NUMERICS, MpcNumerics

    default_library, reason = MPC_NUMERICS.find((), cache_dir())
    assert not reason
    if platform.system() == "Linux" and platform.machine() == "x86_64" and c_compiler() == ["cc"]:
        symbols = subprocess.run(["nm", str(default_library)], capture_output=True, text=True, check=True).stdout
        assert "top_product.avx2" in symbols  # the copy under test is there
    portable_library, reason = replace(MPC_NUMERICS, flags=(*MPC_NUMERICS.flags, "-DCOSIM_PORTABLE")).compile_into(tmp_path)
    assert not reason
    portable, default = MpcNumerics(ctypes.CDLL(str(portable_library))), mpc_numerics()
    rng = np.random.default_rng(24)
    stages, coupled, fixed, inputs = 14, 16, 21, 9
    n = coupled + fixed
    models = np.zeros((stages, n, n + inputs + 1))
    models[:, :coupled, :n] = rng.normal(size=(stages, coupled, n)) * 0.3
    models[:, :coupled, n:] = rng.normal(size=(stages, coupled, inputs + 1))
    for k in range(7):  # robots' double integrators: position <- velocity <- input
        models[:, coupled + k, coupled + 7 + k] = 1.0
        models[:, coupled + 7 + k, n + k % inputs] = 1.0
    results = [library.zoh(models, coupled, 0.5, None) for library in (portable, default)]
    for ours, theirs in zip(*results):
        assert np.array_equal(ours, theirs)
    a_d, b_d, d, _ = results[0]
    taut = rng.normal(size=(stages, 3, n)), rng.normal(size=(stages, 3))
    eliminated = [library.eliminate_tensions(a_d, b_d, d, *taut, 3) for library in (portable, default)]
    for ours, theirs in zip(*eliminated):
        assert np.array_equal(ours, theirs)
    _, _, _, a, b, dd = eliminated[0]
    x0 = rng.normal(size=n)
    for ours, theirs in zip(portable.condense(a, b, dd, x0), default.condense(a, b, dd, x0)):
        assert np.array_equal(ours, theirs)
