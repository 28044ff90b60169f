"""MPC solve time per sample for `ltv` and `nmpc`, and do-mpc (CasADi + IPOPT) on the same model,
horizon, cost and states, side by side in one run, against the 1 s sample time.

Each controller is stepped in closed loop with its own prediction model as the plant
(the same sequence of problems for all three), from the paper's start (payload at rest
on the ground) through the paper's waypoints. Prints median and worst solve times.

    python bench/mpc_solve_time.py [--samples 25]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
import warnings

import numpy as np

from cosim.equilibrium import EquilibriumSolver
from cosim.mpc.controller import MpcController, MpcSettings
from cosim.parameters import PlantParams, UgvParams
from cosim.plant import PlantModel
from cosim.reference import PAPER_WAYPOINTS, WaypointTable
from cosim.simulate import ring_positions

RING_RADIUS = 3.95  # the paper scenario's start: payload resting on the ground


def start_state(params: PlantParams) -> np.ndarray:
    ring = ring_positions(RING_RADIUS)
    eq = EquilibriumSolver(PlantModel(params)).solve(ring)
    x = np.zeros(34)
    x[0:6] = eq.x[0:6]
    x[6], x[7] = eq.outputs["payload.phi"], eq.outputs["payload.theta"]
    for i in range(3):
        x[16 + 6 * i], x[17 + 6 * i] = ring[i]
    return x


def run_ours(solver: str, samples: int) -> list[float]:
    params, settings = PlantParams(), MpcSettings(solver=solver)
    controller = MpcController(params, UgvParams(), settings)
    table = WaypointTable.parse(PAPER_WAYPOINTS)
    x = start_state(params)
    times = []
    for k in range(samples):
        preview = table.at(k + np.arange(1, settings.horizon + 1))
        started = time.perf_counter()
        result = controller.solve(x, preview)
        times.append(time.perf_counter() - started)
        u = np.concatenate([controller.previous_tensions, controller.committed])
        x = np.asarray(controller._functions["step1"](x, u, np.zeros(3))).ravel()
    return times


def run_do_mpc(samples: int) -> list[float]:
    """do-mpc with the same prediction model (its ODE), horizon, sample time, weights and bounds."""
    import casadi as ca

    warnings.filterwarnings("ignore")
    import do_mpc

    params, settings = PlantParams(), MpcSettings()
    ours = MpcController(params, UgvParams(), settings)
    model = do_mpc.model.Model("continuous", "SX")
    x = model.set_variable("_x", "x", (34, 1))
    u = model.set_variable("_u", "u", (9, 1))
    ref = model.set_variable("_tvp", "ref", (3, 1))
    model.set_rhs("x", ours.model.ode(x, ca.DM(ours._select) @ u, ca.DM.zeros(3)))
    model.setup()
    mpc = do_mpc.controller.MPC(model)
    mpc.settings.n_horizon = settings.horizon
    mpc.settings.t_step = settings.sample_time
    mpc.settings.store_full_solution = False
    mpc.settings.nlpsol_opts = {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes"}
    y = ours.model.output(x)
    w_p, w_s = settings.weight_position / settings.position_scale, settings.weight_swing_rate / settings.swing_rate_scale
    lterm = w_p**2 * ca.sumsqr(y[0:3] - ref) + w_s**2 * ca.sumsqr(y[3:5])
    mpc.set_objective(lterm=lterm, mterm=w_p**2 * ca.sumsqr(y[0:3] - ref))
    r_t = (settings.weight_tension_change / settings.tension_scale) ** 2
    r_a = (settings.weight_accel_change / settings.accel_scale) ** 2
    mpc.set_rterm(u=np.r_[[r_t] * 3, [r_a] * 6])
    mpc.bounds["lower", "_u", "u"] = np.r_[[settings.min_tension] * 3, [-0.1] * 6]
    mpc.bounds["upper", "_u", "u"] = np.r_[[1e3] * 3, [0.1] * 6]
    k = ours.model.tether_lengths_sq(x)
    length_sq = params.tethers.length**2
    mpc.set_nl_cons("taut_upper", k - length_sq, ub=1e-4)
    mpc.set_nl_cons("taut_lower", length_sq - k, ub=1e-4)
    table = WaypointTable.parse(PAPER_WAYPOINTS)
    template = mpc.get_tvp_template()
    clock = {"t": 0.0}

    def tvp(t_now):
        for stage in range(settings.horizon + 1):
            template["_tvp", stage, "ref"] = table.at(clock["t"] + stage * settings.sample_time)
        return template

    mpc.set_tvp_fun(tvp)
    mpc.setup()
    state = start_state(params)
    mpc.x0 = state
    mpc.set_initial_guess()
    times = []
    for step in range(samples):
        clock["t"] = float(step)
        started = time.perf_counter()
        u0 = np.asarray(mpc.make_step(state)).ravel()
        times.append(time.perf_counter() - started)
        state = np.asarray(ours._functions["step1"](state, u0, np.zeros(3))).ravel()
    return times


def summary(name: str, times: list[float]) -> str:
    return (f"{name:8s} median {statistics.median(times) * 1e3:8.1f} ms, worst {max(times) * 1e3:8.1f} ms "
            f"(first sample {times[0] * 1e3:.1f} ms), {len(times)} samples, sample time 1000 ms")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=25)
    args = parser.parse_args(argv)
    results = {"ltv": run_ours("ltv", args.samples), "nmpc": run_ours("nmpc", args.samples)}
    try:
        results["do-mpc"] = run_do_mpc(args.samples)
    except ImportError:
        print("do-mpc is not installed (pip install do-mpc): no peer measured", file=sys.stderr)
    for name, times in results.items():
        print(summary(name, times))
    if "do-mpc" in results:
        peer = statistics.median(results["do-mpc"])
        for name in ("ltv", "nmpc"):
            print(f"median ratio {name}/do-mpc: {statistics.median(results[name]) / peer:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
