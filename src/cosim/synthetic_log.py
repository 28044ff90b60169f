"""Synthetic measured logs for `cosim validate-model`: SYNTHETIC, made by simulation, not measured.

One of the paper's feed-forward experiments (cosim.profiles.paper_case) is driven through the
robot emulator's physics (cosim.wheels.GroundRobot: PI wheel loops, motor lag and wheel slip,
a different slip per robot as the paper saw in Case 2): the commanded body velocities become
wheel-speed references (inverse kinematics, 20 Hz), the slipping wheels move the robots less
than commanded. The plant, with "true" parameters that may differ from the nominal ones,
follows the robots' true motion. Positions are recorded with seeded Gaussian noise.

Columns (the format validate-model reads, docs/validation.md): time [s], ugv{i}.x, ugv{i}.y
[m], ugv{i}.vx, ugv{i}.vy [m/s], payload.x, payload.y, payload.z [m]; '#' lines are comments,
the first ones say that the log is synthetic and how it was made.

    python -m cosim.synthetic_log --case 2 --drag 0.6 --out balloon_app/data/synthetic/case2_slip.csv
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .equilibrium import EquilibriumSolver
from .integrators import Stepper
from .parameters import N_UGV, PlantParams, UgvParams
from .plant import PlantModel
from .profiles import paper_case
from .simulate import ring_positions
from .mecanum import wheel_matrix
from .wheels import GroundRobot, WheelParams
from .robot_layout import robot_name

STEP = 0.05  # [s]: the command and log period (20 Hz)


@dataclass(frozen=True)
class SyntheticExperiment:
    """A simulated experiment with known truths, written as a measured log."""
    case: int = 2
    duration: float = 20.0  # [s]
    ring_radius: float = 3.5  # [m]: UGVs start on this ring, the payload hanging free
    amplitude: float = 0.05  # [m/s^2]
    start: float = 2.0  # [s]
    t_accel: float = 3.0  # [s]
    t_coast: float = 2.0  # [s]
    slips: tuple[float, float, float] = (0.05, 0.2, 0.1)
    balloon_drag: float = 0.6  # the "true" balloon drag coefficient (nominal 0.47)
    position_noise: float = 0.002  # [m], standard deviation of every recorded position
    velocity_noise: float = 0.005  # [m/s], standard deviation of every recorded velocity
    seed: int = 0


def generate(experiment: SyntheticExperiment) -> tuple[list[str], np.ndarray]:
    """(column names, rows): the synthetic log of ``experiment``."""
    params = PlantParams()
    params = replace(params, balloon=replace(params.balloon, drag_coefficient=experiment.balloon_drag))
    ugv_params = UgvParams()
    moves = paper_case(experiment.case, experiment.amplitude, experiment.start, experiment.t_accel, experiment.t_coast)
    ring = ring_positions(experiment.ring_radius)
    robots = [GroundRobot(ugv_params, WheelParams(slip=s), np.array([*xy, 0.0])) for xy, s in zip(ring, experiment.slips)]
    inverse = wheel_matrix(ugv_params)
    plant = PlantModel(params)
    stepper = Stepper(plant.rhs)
    x = EquilibriumSolver(plant).solve(ring).x
    commanded = np.zeros((3, 2))
    rows = []
    steps = int(round(experiment.duration / STEP))
    for k in range(steps + 1):
        t = k * STEP
        pose = np.array([r.pose[0:2] for r in robots])
        velocity = np.array([r.velocity for r in robots])
        if k < steps:  # the robots move first: the plant sees the acceleration of the coming interval
            commanded = commanded + STEP * np.array([m.acceleration(t) for m in moves])  # heading 0: world = body
            for robot, v in zip(robots, commanded):
                robot.step(inverse @ np.array([v[0], v[1], 0.0]), STEP)
        acceleration = (np.array([r.velocity for r in robots]) - velocity) / STEP if k < steps else np.zeros((3, 2))
        ugv = np.column_stack([pose, velocity, acceleration]).ravel()
        out = plant.output_dict(x, ugv)
        rows.append([t, *np.column_stack([pose, velocity]).ravel(), out["payload.x"], out["payload.y"], out["payload.z"]])
        if k < steps:
            x = stepper.advance(x, ugv, np.zeros(3), STEP)
    table = np.array(rows)
    rng = np.random.default_rng(experiment.seed)
    positions = [c for c in range(1, 13) if (c - 1) % 4 in (0, 1)] + [13, 14, 15]
    velocities = [c for c in range(1, 13) if (c - 1) % 4 in (2, 3)]
    table[:, positions] += rng.normal(0.0, experiment.position_noise, size=(len(table), len(positions)))
    table[:, velocities] += rng.normal(0.0, experiment.velocity_noise, size=(len(table), len(velocities)))
    names = ["time"] + [f"{robot_name(i)}.{f}" for i in range(1, N_UGV + 1) for f in ("x", "y", "vx", "vy")]
    names += ["payload.x", "payload.y", "payload.z"]
    return names, table


def write(path: Path, experiment: SyntheticExperiment) -> Path:
    """Write ``experiment`` as a log CSV (docs/validation.md's columns) to ``path``."""
    names, table = generate(experiment)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    header = [
        "# SYNTHETIC LOG: made by simulation (python -m cosim.synthetic_log), not measured.",
        f"# experiment: {experiment}",
        "# robots: cosim.wheels.GroundRobot (PI wheel loops, motor lag, wheel slip); plant: cosim.plant with",
        f"#   balloon.drag_coefficient = {experiment.balloon_drag} (nominal 0.47); noise: positions "
        f"{experiment.position_noise} m, velocities {experiment.velocity_noise} m/s",
    ]
    with open(path, "w") as handle:
        handle.write("\n".join(header) + "\n" + ",".join(names) + "\n")
        for row in table:
            handle.write(",".join(f"{v:.6f}" if i == 0 else f"{v:.7g}" for i, v in enumerate(row)) + "\n")
    return path


def main(argv: list[str] | None = None) -> int:
    """The command line entry point; returns the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", type=int, default=2, choices=(1, 2, 3))
    parser.add_argument("--drag", type=float, default=0.6, help="true balloon drag coefficient")
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    experiment = SyntheticExperiment(case=args.case, balloon_drag=args.drag, duration=args.duration, seed=args.seed)
    print(write(args.out, experiment))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
