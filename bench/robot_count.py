"""The paper's task with 3, 4, 6, 8 and 12 robots: tracking, and the MPC's solve times (median and worst) per
robot count for ltv and nmpc, with their ratio to three robots, in one run (the shipped scenarios; 8 and 12:
paper_six_robots with counts.robots = N, its FMUs built on first use); then one robot of six stopping dead at
12 s (balloon_app/scenarios/events/one_robot_stops.yaml) under each stall response.

    python bench/robot_count.py [--repeats 5] [--part solve-times|stop|stop-timed|both]

``stop-timed``: the stop with ltv and nmpc, each command taking effect once its measured solve time has passed
(Mpc.fmu timing.compute_time = measured, cosim.controllers.timing) against the instant solver.

Solve times are Mpc.fmu's ``solve_time`` output at each sample (every 1 s of the 40 s task, ``--repeats`` runs):
the wall time of one controller computation on this machine. Tracking is the paper's figures (bench/common.py tracking_row).
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
from pathlib import Path

import numpy as np

from common import REPO, robot_numbers, run_variants, tracking_row

#: The shipped scenario of each robot count (None: paper_six_robots extended with counts.robots = N).
SCENARIOS = {3: "paper_closed_loop", 4: "paper_four_robots", 6: "paper_six_robots", 8: None, 12: None}
KINDS = ("ltv", "nmpc")
STOP_EVENTS = REPO / "balloon_app" / "scenarios" / "events" / "one_robot_stops.yaml"
#: The MPC's responses to a robot stopping dead, as Mpc.fmu overrides.
STOP_VARIANTS = {"found, payload held (default)": {}, "found, tracking on": {"mpc.mpc.stall_response": "continue"},
                 "not looked for (stall_speed 1e3)": {"mpc.mpc.stall_speed": 1e3}}


def solve_times(d) -> np.ndarray:
    """[s] Mpc.fmu's solve_time at its samples: the outputs published 0.05 s (one base step) after each."""
    t = d["time"]
    sampled = np.isclose(np.mod(t - 0.05 + 1e-9, 1.0), 0.0, atol=1e-6)
    return d["mpc.solve_time"][sampled]


def stop_table() -> list[str]:
    """One robot of six stopping dead: what the payload and the tethers do after 12 s, per response."""
    lines = ["| response | run | found at | payload z min | ground force max | string min | tether max | "
             "payload from the hold point (max, RMS after 20 s) |", "|---|---|---|---|---|---|---|---|"]
    for label, overrides in STOP_VARIANTS.items():
        d, status = run_variants("paper_six_robots", {label: overrides}, events=STOP_EVENTS, allow_failure=True)[label]
        t = d["time"]
        after = t >= 12.0
        stopped = np.flatnonzero(d["mpc.status"] == 3)
        found = f"{t[stopped[0]]:.2f} s" if len(stopped) else "never"
        hold = np.array([d[f"plant.payload.{a}"][np.argmin(np.abs(t - 13.0))] for a in "xyz"])
        distance = np.linalg.norm(np.column_stack([d[f"plant.payload.{a}"] for a in "xyz"]) - hold, axis=1)[t >= 20.0]
        spread = f"{distance.max() * 1e3:.0f} mm, {np.sqrt(np.mean(distance ** 2)) * 1e3:.0f} mm" if len(distance) else "-"
        tethers = max(d[f"plant.tether{i}.tension"][after].max() for i in robot_numbers(d))
        lines.append(f"| {label} | {status} | {found} | {d['plant.payload.z'][after].min():.3f} m | "
                     f"{d['plant.ground.normal_force'][after].max():.2f} N | {d['plant.payload.tension'][after].min():.2f} N | "
                     f"{tethers:.1f} N | {spread} |")
    return lines


def timed_stop_table() -> list[str]:
    """One robot of six stopping dead, ltv and nmpc, with each command taking effect once its measured solve time
    has passed (Mpc.fmu timing.compute_time = measured) against the instant solver of the plain co-simulation."""
    lines = ["| MPC | solve time | run | solves (median, worst) | time with a late command | payload z min after 12 s | "
             "payload from the hold point after 20 s (max) |", "|---|---|---|---|---|---|---|"]
    for kind in KINDS:
        for timing in ("instant", "measured"):
            label = f"{kind}, {timing}"
            overrides = {"mpc.controller.kind": kind, "mpc.timing.compute_time": timing}
            d, status = run_variants("paper_six_robots", {label: overrides}, events=STOP_EVENTS, allow_failure=True)[label]
            t, step = d["time"], d["time"][1] - d["time"][0]
            solves = np.unique(d["mpc.solve_time"][d["mpc.solve_time"] > 0])
            late = np.count_nonzero(d["mpc.status"] == 5) * step
            hold = np.array([d[f"plant.payload.{a}"][np.argmin(np.abs(t - 13.0))] for a in "xyz"])
            distance = np.linalg.norm(np.column_stack([d[f"plant.payload.{a}"] for a in "xyz"]) - hold, axis=1)[t >= 20.0]
            lines.append(f"| {kind} | {timing} | {status} | {np.median(solves) * 1e3:.0f} ms, {solves.max() * 1e3:.0f} ms | "
                         f"{late:.1f} s of {t[-1]:g} s | {d['plant.payload.z'][t >= 12.0].min():.3f} m | "
                         f"{distance.max() * 1e3:.0f} mm |" if len(distance) else f"| {kind} | {timing} | {status} | |||||")
    return lines


def counted_scenario(robots: int, folder: Path) -> Path:
    """A TOML source in ``folder``: paper_six_robots with ``robots`` robots on its ring."""
    source = folder / f"paper_{robots}_robots.toml"
    source.write_text(f'extends = "paper_six_robots"\nname = "paper_{robots}_robots"\ncounts = {{ robots = {robots} }}\n')
    return source


def solve_time_table(repeats: int) -> list[str]:
    """Tracking and solve times per robot count and formulation, over ``repeats`` runs of each (interleaved:
    3, 4, 6, 3, 4, 6, ..., so the machine's load falls on every count alike)."""
    lines = ["| robots | MPC | error 30-40 s (max) | min tension | solve median | solve worst | median / 3 robots |",
             "|---|---|---|---|---|---|---|"]
    rows, times = {}, {}
    with tempfile.TemporaryDirectory(prefix="cosim-bench-") as scratch:
        sources = {robots: scenario or counted_scenario(robots, Path(scratch)) for robots, scenario in SCENARIOS.items()}
        for _ in range(repeats):
            for robots, scenario in sources.items():
                variants = {kind: {"mpc.controller.kind": kind} for kind in KINDS}
                for kind, d in run_variants(scenario, variants).items():
                    if len(robot_numbers(d)) != robots:
                        raise SystemExit(f"{scenario}: {len(robot_numbers(d))} robots, expected {robots}")
                    rows[robots, kind] = tracking_row(d)  # the same every run: the simulation is deterministic
                    times.setdefault((robots, kind), []).append(solve_times(d))
    for (robots, kind), row in rows.items():
        samples = np.concatenate(times[robots, kind])
        median = statistics.median(samples)
        base = statistics.median(np.concatenate(times[3, kind]))
        lines.append(f"| {robots} | {kind} | {row['max_error'] * 1e3:.1f} mm | {row['min_tension']:.2f} N | "
                     f"{median * 1e3:.1f} ms | {samples.max() * 1e3:.1f} ms | {median / base:.2f} |")
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="runs of each scenario and formulation (solve times)")
    parser.add_argument("--part", choices=("solve-times", "stop", "stop-timed", "both"), default="both")
    args = parser.parse_args(argv)
    if args.part in ("solve-times", "both"):
        print("\n".join(solve_time_table(args.repeats)))
    if args.part in ("stop", "both"):
        print("\n".join(stop_table()))
    if args.part in ("stop-timed", "both"):
        print("\n".join(timed_stop_table()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
