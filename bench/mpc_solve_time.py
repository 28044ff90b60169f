"""MPC solve time per sample for `ltv` and `nmpc`, and do-mpc (CasADi + IPOPT) on the same model,
horizon, cost and states, side by side in one run, against the 1 s sample time.

Each controller runs in closed loop with the plant model (elastic tethers, cosim.plant,
integrated directly, no FMI), from the paper's start (payload at rest on the ground)
through the paper's waypoints; a command computed at t applies from t + 1 s, as in the
co-simulation. Prints median and worst solve times per sample.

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


def measured_state(plant: PlantModel, x: np.ndarray, ugv: np.ndarray) -> np.ndarray:
    """The MPC's 34 states from the plant state and the UGV states (n x 6)."""
    out = plant.output_dict(x, np.column_stack([ugv[:, [0, 1, 3, 4]], np.zeros((len(ugv), 2))]).ravel())
    names = ["balloon.x", "balloon.y", "balloon.z", "balloon.phi", "balloon.theta", "balloon.psi",
             "payload.phi", "payload.theta", "balloon.vx", "balloon.vy", "balloon.vz",
             "balloon.dphi", "balloon.dtheta", "balloon.dpsi", "payload.dphi", "payload.dtheta"]
    return np.concatenate([[out[n] for n in names], ugv.ravel()])


def closed_loop(decide, samples: int) -> list[float]:
    """Run ``decide(t, state) -> accelerations (n x 2)`` every 1 s for ``samples`` s; returns solve times."""
    from cosim.integrators import Stepper
    from cosim.ugv import UgvModel

    params = PlantParams()
    plant, ugv_model = PlantModel(params), UgvModel(UgvParams())
    stepper = Stepper(plant.rhs)
    ring = ring_positions(RING_RADIUS)
    x = EquilibriumSolver(plant).solve(ring).x
    ugv = np.zeros((3, 6))
    ugv[:, 0:2] = ring
    applied, times = np.zeros((3, 2)), []
    for second in range(samples):
        started = time.perf_counter()
        command = decide(float(second), measured_state(plant, x, ugv))
        times.append(time.perf_counter() - started)
        for _ in range(20):  # 1 s of plant at 0.05 s, the previous command applying
            a = np.column_stack([applied, np.zeros(3)])
            inputs = np.column_stack([ugv[:, 0], ugv[:, 1], ugv[:, 3], ugv[:, 4], a[:, 0], a[:, 1]]).ravel()
            x = stepper.advance(x, inputs, np.zeros(3), 0.05)
            ugv = np.array([np.asarray(ugv_model.step(u, aa, 0.05)).ravel() for u, aa in zip(ugv, a)])
        applied = np.clip(command, -0.1, 0.1)
    return times


def run_ours(solver: str, samples: int, **options) -> list[float]:
    settings = MpcSettings(formulation=solver, **options)
    controller = MpcController(PlantParams(), UgvParams(), settings)
    for report in controller.compile_reports:
        if report.library is None:
            print(f"{report.name}: not compiled ({report.reason})", file=sys.stderr)
    table = WaypointTable.parse(PAPER_WAYPOINTS)
    statuses = []

    def decide(t: float, state: np.ndarray) -> np.ndarray:
        result = controller.solve(state, table.at(t + np.arange(1, settings.horizon + 1)))
        statuses.append(result.status)
        return result.accelerations[:, 0:2]

    times = closed_loop(decide, samples)
    print(f"{solver} {options or ''}: statuses {sorted(set(statuses))} (0 ok, 1 previous plan, 2 braking)")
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
    mpc.x0 = start_state(params)
    mpc.set_initial_guess()

    def decide(t: float, state: np.ndarray) -> np.ndarray:
        clock["t"] = t
        u0 = np.asarray(mpc.make_step(state)).ravel()
        return u0[3:9].reshape(3, 2)

    return closed_loop(decide, samples)


def _gap(message: str) -> float:
    return float(message.split("gap ")[1].split()[0]) if "gap " in message else float("nan")


def convergence(samples: int) -> list[str]:
    """nmpc replayed at every sample of a closed loop (driven by the default nmpc): shooting gaps
    and the distance of the next command from a 60-iteration solution, per SQP variant."""
    table = WaypointTable.parse(PAPER_WAYPOINTS)
    driver = MpcController(PlantParams(), UgvParams(), MpcSettings(formulation="nmpc"))
    recorded = []

    def decide(t: float, state: np.ndarray) -> np.ndarray:
        recorded.append((t, state.copy(), driver.memory()))
        return driver.solve(state, table.at(t + np.arange(1, 16))).accelerations[:, 0:2]

    closed_loop(decide, samples)

    def replay(t, state, memory, **options):
        controller = MpcController(PlantParams(), UgvParams(), MpcSettings(formulation="nmpc", **options))
        controller.restore(memory)
        result = controller.solve(state, table.at(t + np.arange(1, 16)))
        return result.accelerations[:, 0:2].ravel(), _gap(result.message)

    variants = {"3 iterations": {"max_iterations": 3},
                "3 iterations, full steps (step_damping 0)": {"max_iterations": 3, "step_damping": 0.0},
                "10 iterations": {"max_iterations": 10},
                "default (up to 60 iterations, gap 1e-8)": {}}
    gaps, errors, reference_gaps = {k: [] for k in variants}, {k: [] for k in variants}, []
    for t, state, memory in recorded[1:]:  # the first sample has no previous plan to restore
        reference, reference_gap = replay(t, state, memory, max_iterations=60, defect_tolerance=1e-10)
        reference_gaps.append(reference_gap)
        for name, options in variants.items():
            command, gap = replay(t, state, memory, **options)
            gaps[name].append(gap)
            errors[name].append(float(np.abs(command - reference).max()))
    lines = [(f"nmpc replayed at {len(reference_gaps)} samples; reference: 60 iterations, its largest gap "
              f"{max(reference_gaps):.1e} (median {statistics.median(reference_gaps):.1e})")]
    for name in variants:
        lines.append(f"{name:45s} gap median {statistics.median(gaps[name]):.1e}, largest {max(gaps[name]):.1e}; "
                     f"next command off the reference by median {statistics.median(errors[name]):.1e}, "
                     f"largest {max(errors[name]):.1e} m/s^2")
    return lines


def first_compile_time() -> str:
    """Wall time of building a controller with an empty compile cache (cosim.mpc.codegen)."""
    import os
    import tempfile

    previous = os.environ.get("COSIM_JIT_CACHE")
    with tempfile.TemporaryDirectory() as folder:
        os.environ["COSIM_JIT_CACHE"] = folder
        try:
            started = time.perf_counter()
            controller = MpcController(PlantParams(), UgvParams(), MpcSettings())
            elapsed = time.perf_counter() - started
        finally:
            if previous is None:
                os.environ.pop("COSIM_JIT_CACHE")
            else:
                os.environ["COSIM_JIT_CACHE"] = previous
    built = [r.name for r in controller.compile_reports if r.built]
    return f"first controller with an empty compile cache: {elapsed:.1f} s (compiled: {', '.join(built) or 'nothing'})"


def jacobian_operations() -> str:
    """Operations per point of the model's Jacobians: implicit function theorem against differentiating the solve."""
    import casadi as ca

    model = MpcController(PlantParams(), UgvParams(), MpcSettings(code_generation=False)).model
    x, u, wind = ca.SX.sym("x", model.n_x), ca.SX.sym("u", model.n_u), ca.SX.sym("wind", 3)
    xdot = model.ode(x, u, wind)
    direct = ca.Function("direct", [x, u, wind], [xdot, ca.jacobian(xdot, x), ca.jacobian(xdot, u)])
    implicit = ca.Function("implicit", [x, u, wind], model.linearised(x, u, wind))  # SX, as ``direct``
    return (f"linearisation: {implicit.n_instructions()} operations per point (implicit Jacobians), "
            f"{direct.n_instructions()} differentiating the solve")


def summary(name: str, times: list[float]) -> str:
    return (f"{name:9s} median {statistics.median(times) * 1e3:8.1f} ms, worst {max(times) * 1e3:8.1f} ms "
            f"(first sample {times[0] * 1e3:.1f} ms), {len(times)} samples, sample time 1000 ms")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=25)
    parser.add_argument("--ablation", action="store_true",
                        help="also run ltv without its compiled model functions (code generation)")
    parser.add_argument("--convergence", action="store_true",
                        help="only print nmpc's convergence: gaps and command errors after 3 and 10 SQP iterations")
    args = parser.parse_args(argv)
    if args.convergence:
        print("\n".join(convergence(args.samples)))
        return 0
    defaults = MpcSettings()
    print(f"settings: ltv and nmpc with qp_solver={defaults.qp_solver}, code_generation={defaults.code_generation}, "
          f"the sample in C; nmpc max_iterations={defaults.max_iterations}, nmpc-rti 1")
    print(jacobian_operations())
    print(first_compile_time())
    results = {"ltv": run_ours("ltv", args.samples), "nmpc": run_ours("nmpc", args.samples),
               "nmpc-rti": run_ours("nmpc", args.samples, max_iterations=1)}
    if args.ablation:
        results["ltv-vm"] = run_ours("ltv", args.samples, code_generation=False)
    try:
        results["do-mpc"] = run_do_mpc(args.samples)
    except ImportError:
        print("do-mpc is not installed (pip install do-mpc): no peer measured", file=sys.stderr)
    for name, times in results.items():
        print(summary(name, times))
    if "do-mpc" in results:
        peer = statistics.median(results["do-mpc"])
        for name in ("ltv", "nmpc", "nmpc-rti"):
            print(f"median ratio {name}/do-mpc: {statistics.median(results[name]) / peer:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
