"""Physical starts or a clear error, through BalloonPlant.fmu and `cosim run`.

Expectations derived independently of the solver: by the three-fold symmetry of
a regular ring, relabelling or rotating it moves nothing physical (the same
height and tensions, the yaw turned with the labels); a formation whose labels
run against the anchors' order, robots on one spot, a payload heavier than the
net lift (3 kg: 29.4 N against 21.2 N) and robots beyond the tethers' reach have
no taut rest state, and the run must say so at initialisation.
"""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from orchestrator.results import read_results

from .test_bad_inputs import without_fmu_summary

COSIM = [sys.executable, "-m", "balloon_app"]
RADIUS = 3.5  # [m]: the default ring


def ring(radius: float = RADIUS, turn: float = 0.0) -> np.ndarray:
    angles = turn + 2 * np.pi * np.arange(3) / 3
    return radius * np.column_stack([np.cos(angles), np.sin(angles)])


def rest_scenario(path, fmu_dir, xy: np.ndarray, plant: str = "", stop: float = 1.0):
    """Plant and three Ugv.fmu standing still at ``xy``."""
    lines = ['name = "rest"', "base_step = 0.05", f"stop_time = {stop}", f'fmu_dir = "{fmu_dir}"', "connections = ["]
    for i in (1, 2, 3):
        lines += [f'"ugv{i}.{a} -> plant.ugv{i}.{a}",' for a in ("x", "y", "vx", "vy")]
        lines += [f'"ugv{i}.applied_{a} -> plant.ugv{i}.{a}",' for a in ("ax", "ay")]
    lines += ["]", "[components.plant]", 'fmu = "BalloonPlant.fmu"', f"parameters = {{ {plant} }}"]
    for i, (x, y) in enumerate(xy, start=1):
        lines += [f"[components.ugv{i}]", 'fmu = "Ugv.fmu"', f"parameters = {{ x0 = {float(x)!r}, y0 = {float(y)!r} }}"]
    path.write_text("\n".join(lines) + "\n")
    return path


def cosim_run(scenario, out, *extra):
    return subprocess.run([*COSIM, "run", str(scenario), "--out", str(out), "--quiet", *extra],
                          capture_output=True, text=True, timeout=300)


def start_of(out) -> dict:
    d = read_results(out)
    return {k: v[0] for k, v in d.items()} | {"last": {k: v[-1] for k, v in d.items()}}


@pytest.fixture(scope="module")
def fmu_dir(built_fmus):
    return built_fmus["BalloonPlant"].parent


@pytest.fixture(scope="module")
def reference(fmu_dir, tmp_path_factory):
    folder = tmp_path_factory.mktemp("reference")
    done = cosim_run(rest_scenario(folder / "s.toml", fmu_dir, ring()), folder / "out")
    assert done.returncode == 0, done.stderr
    return start_of(folder / "out")


@pytest.mark.parametrize("name, xy, yaw", [
    ("labels rotated by one", ring()[[1, 2, 0]], 2 * math.pi / 3),
    ("labels rotated by two", ring()[[2, 0, 1]], -2 * math.pi / 3),
    ("formation turned by 1 rad", ring(turn=1.0), 1.0),
    ("formation turned by -2.5 rad", ring(turn=-2.5), -2.5),
    ("formation moved", ring() + [4.0, -2.0], 0.0),
])
def test_symmetric_starts_are_the_same_rest_state(name, xy, yaw, fmu_dir, reference, tmp_path):
    done = cosim_run(rest_scenario(tmp_path / "s.toml", fmu_dir, xy), tmp_path / "out")
    assert done.returncode == 0, done.stderr
    start = start_of(tmp_path / "out")
    assert start["plant.balloon.z"] == pytest.approx(reference["plant.balloon.z"], abs=1e-6)
    tensions = sorted(start[f"plant.tether{i}.tension"] for i in (1, 2, 3))
    assert tensions == pytest.approx([reference["plant.tether1.tension"]] * 3, abs=1e-6)
    turned = (start["plant.balloon.psi"] - yaw + math.pi) % (2 * math.pi) - math.pi
    assert turned == pytest.approx(0.0, abs=1e-6)
    for key in ("plant.balloon.z", "plant.payload.x", "plant.payload.y", "plant.payload.z"):  # it stays at rest
        assert start["last"][key] == pytest.approx(start[key], abs=1e-5)


def test_an_uneven_ring_starts_at_rest_with_every_tether_taut(fmu_dir, tmp_path):
    xy = np.array([[3.5, 0.0], [-1.5, 2.8], [-2.0, -2.5]])
    done = cosim_run(rest_scenario(tmp_path / "s.toml", fmu_dir, xy), tmp_path / "out")
    assert done.returncode == 0, done.stderr
    start = start_of(tmp_path / "out")
    assert all(start[f"plant.tether{i}.tension"] > 1.0 for i in (1, 2, 3))
    assert start["plant.balloon.z"] - 1.1 > 0.5
    assert start["last"]["plant.payload.z"] == pytest.approx(start["plant.payload.z"], abs=1e-5)


@pytest.mark.parametrize("name, xy, plant, expected", [
    ("mirrored order", ring()[[0, 2, 1]], "", "robots stand in the order ugv1, ugv3, ugv2"),
    ("robots on one spot", np.array([[1.0, 0.0], [1.0, 0.0], [-1.0, 1.0]]), "",
     "ugv1 and ugv2 stand 0.000 m apart"),
    ("payload heavier than the lift", ring(), '"payload.mass" = 3.0',
     "the payload's weight 29.4 N is not less than the balloon's net lift 21.2 N"),
    ("robots too far apart", ring(9.0), "", "too far for tethers of length 4 m"),
])
def test_starts_without_an_equilibrium_are_refused_before_time_0(name, xy, plant, expected, fmu_dir, tmp_path):
    """The user's start (exit 2, one line naming why), found while the plant initialises: nothing is written."""
    done = cosim_run(rest_scenario(tmp_path / "s.toml", fmu_dir, xy, plant), tmp_path / "out")
    assert done.returncode == 2, done.stderr
    lines = without_fmu_summary(done.stderr.strip().splitlines())
    assert len(lines) == 1 and "refused at initialisation, before time 0" in lines[0] and expected in lines[0]
    assert "Traceback" not in done.stderr
    assert not (tmp_path / "out" / "metadata.json").exists() and not (tmp_path / "out" / "results.csv").exists()


@pytest.mark.parametrize("event, expected", [
    ("{ time: 0.5, model: plant, variable: ugv1.x, action: override, value: 3.8 }", ".tension = "),
    ("{ time: 0.5, model: plant, variable: ugv1.x, action: bias, value: 0.5 }", ".stretch = "),
])
def test_a_non_physical_state_stops_the_run_naming_the_quantity_and_the_time(event, expected, fmu_dir, tmp_path):
    """A robot jumped away: its tether is overstretched (the default limits: 200 N, 0.05 m beyond its length)."""
    events = tmp_path / "jump.yaml"
    events.write_text(f"events:\n  - {event}\n")
    plant = '"limits.max_tension" = 100000.0' if "stretch" in expected else ""
    done = cosim_run(rest_scenario(tmp_path / "s.toml", fmu_dir, ring(), plant), tmp_path / "out",
                     "--events", str(events))
    assert done.returncode == 1, done.stderr
    assert "non-physical state at t = 0.55 s" in done.stderr and expected in done.stderr
    assert "results up to t = 0.5 s" in done.stderr


def test_the_limits_name_a_balloon_below_the_ground_and_inside_a_robot(elastic_model):
    """Hand-made states: the balloon's bottom 0.1 m under the ground; its surface 0.1 m from a robot's centre."""
    from cosim.equilibrium import limit_problems

    radius = elastic_model.params.balloon.radius
    x = np.zeros(18)
    x[2] = radius - 0.1
    calm = {f"tether{i}.{q}": 0.0 for i in (1, 2, 3) for q in ("tension", "stretch")}
    far = np.array([[10.0, 0.0], [-10.0, 0.0], [0.0, 10.0]])
    assert limit_problems(elastic_model, x, calm, far) == ["balloon below the ground: its bottom at z = -0.100 m"]
    x[2] = 5.0
    near = far.copy()
    near[1] = [0.0, 0.0]
    x[2] = radius + 0.1
    problems = limit_problems(elastic_model, x, calm, near)
    assert problems == ["balloon inside ugv2: its surface 0.100 m from the robot's centre (limits.robot_radius 0.25 m)"]
