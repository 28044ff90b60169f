"""The formation, the balloon's heading and the robots' rest (cosim.mpc.formation) over 120 s of the paper's task."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cosim.mpc.controller import MpcController, MpcSettings
from cosim.parameters import PlantParams, UgvParams

SCENARIO = Path(__file__).resolve().parent.parent / "balloon_app" / "scenarios" / "paper_closed_loop.toml"
PAPER_COST = {"mpc.mpc.weight_formation": 0.0, "mpc.mpc.weight_heading": 0.0, "mpc.mpc.weight_ugv_speed": 0.0}


def run_paper_task(built_fmus, folder: Path, stop_time: float, **parameters) -> dict:
    from balloon_app.build import pack_source
    from orchestrator.results import read_results
    from orchestrator.run import RunOptions, run

    archive = pack_source(SCENARIO, built_fmus["BalloonPlant"].parent, folder / "paper.ssp")
    result = run(archive, RunOptions(out=folder / "run", stop_time=stop_time, overrides=parameters))
    assert result.status == "completed"
    return read_results(folder / "run")


def formation_turn_deg(d) -> np.ndarray:
    """Each sample's mean turn of the robots about their centroid since t = 0 [deg] (unwrapped bearings)."""
    x = np.column_stack([d[f"ugv{i}.x"] for i in (1, 2, 3)])
    y = np.column_stack([d[f"ugv{i}.y"] for i in (1, 2, 3)])
    bearing = np.unwrap(np.arctan2(y - y.mean(axis=1, keepdims=True), x - x.mean(axis=1, keepdims=True)), axis=0)
    return np.degrees((bearing - bearing[0]).mean(axis=1))


@pytest.mark.parametrize("kind", ["ltv", "nmpc"])
def test_formation_heading_and_rest_hold_over_120_s_with_the_paper_figures(built_fmus, tmp_path, kind):
    d = run_paper_task(built_fmus, tmp_path, 120.0, **{"mpc.controller.kind": kind})
    t = d["time"]
    assert np.abs(formation_turn_deg(d)).max() < 5.0
    assert np.abs(d["plant.balloon.dpsi"][t >= 60.0]).max() < 0.01  # rad/s
    speeds = np.hypot(np.column_stack([d[f"ugv{i}.vx"] for i in (1, 2, 3)]),
                      np.column_stack([d[f"ugv{i}.vy"] for i in (1, 2, 3)]))
    assert speeds[t >= 60.0].max() < 0.005  # at rest once the payload has settled (m/s)
    settled = t >= 30.0
    error = np.sqrt(sum((d[f"plant.payload.{a}"] - d[f"mpc.ref.{a}"]) ** 2 for a in "xyz"))
    assert error[settled].max() < 0.03  # the paper's 3 cm, over the whole 90 s after settling
    assert max(np.abs(d[f"plant.payload.d{a}"][settled]).max() for a in ("phi", "theta")) < 0.02  # rad/s
    accelerations = np.column_stack([d[f"ugv{i}.applied_a{a}"] for i in (1, 2, 3) for a in "xy"])
    assert np.abs(accelerations).max() <= 0.1 + 1e-12
    assert min(d[f"plant.tether{i}.tension"].min() for i in (1, 2, 3)) > 0.0


def test_the_papers_cost_lets_the_formation_turn(built_fmus, tmp_path):
    """Without the formation, heading and rest terms the optimum drifts along the robots' free motions: the
    formation turns by tens of degrees while the payload is held (what the terms are for)."""
    d = run_paper_task(built_fmus, tmp_path, 120.0, **PAPER_COST)
    assert np.abs(formation_turn_deg(d)).max() > 20.0
    speeds = np.hypot(d["ugv1.vx"], d["ugv1.vy"])
    assert speeds[d["time"] >= 60.0].max() > 0.01


RING = np.array([[3.95, 0.0], [-1.975, 3.4208], [-1.975, -3.4208]])


def formation_rows_only(ring: np.ndarray) -> np.ndarray:
    """The C controller's formation rows (cosim.mpc.core, the heading and speed terms off) for robots held at
    ``ring`` (n, 2) [m], over the robots' x, y only, in the order x1, y1, x2, y2, ..."""
    settings = MpcSettings(weight_heading=0.0, weight_ugv_speed=0.0, formation_scale=1.0, code_generation=False)
    controller = MpcController(PlantParams(), UgvParams(), settings)
    state = np.zeros(controller.model.layout.size)
    for i, (x, y) in enumerate(ring):
        state[controller.model.layout.ugv_index(i, "x")], state[controller.model.layout.ugv_index(i, "y")] = x, y
    controller.core.hold_formation(state)
    rows, targets = controller.core.state_cost()
    assert np.all(targets == 0.0) and len(rows) == len(ring)
    return rows[:, controller.qp_constants.position_index]


@pytest.mark.parametrize("labels", [(0, 1, 2), (2, 0, 1), (1, 2, 0)])
def test_formation_rows_see_a_turn_and_nothing_of_a_translation_or_a_spread(labels):
    """A turn by 1e-3 rad about the centroid: each row reads the robot's sideways offset, the angle times its
    radius (to first order); a translation and a uniform spread read nothing."""
    ring = RING[list(labels)]
    rows = formation_rows_only(ring)
    angle = 1e-3
    turned = ring @ np.array([[np.cos(angle), np.sin(angle)], [-np.sin(angle), np.cos(angle)]])
    radius = np.linalg.norm(ring - ring.mean(axis=0), axis=1)
    assert rows @ turned.ravel() == pytest.approx(angle * radius, rel=1e-6)  # each robot's sideways offset
    moved = ring + [0.7, -0.3]
    spread = ring.mean(axis=0) + 0.8 * (ring - ring.mean(axis=0))
    for shape in (moved, spread):
        assert np.abs(rows @ shape.ravel()).max() < 1e-12


