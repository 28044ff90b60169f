"""The shipped scenarios as structure: each connection written once across all of them (templates and
``extends``), the robots generated from a ring (balloon_app.formation), and the base they all extend at rest."""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest

from balloon_app.formation import formation
from balloon_app.library import SCENARIO_SOURCES
from orchestrator.errors import ScenarioError

SOURCES = sorted(SCENARIO_SOURCES.glob("*.toml"))


def connection_lines(data: dict) -> list[str]:
    """The connection strings a source writes: its connections and its templates' connections and matches."""
    lines = list(data.get("connections", []))
    for template in data.get("templates", []):
        lines += template.get("connections", []) + ([template["match"]] if "match" in template else [])
    return lines


def test_no_connection_line_is_written_twice_across_the_shipped_scenarios():
    seen: dict[str, str] = {}
    for source in SOURCES:
        for line in connection_lines(tomllib.loads(source.read_text())):
            assert line not in seen, f"{line!r} is written in {seen[line]} and in {source.name}"
            seen[line] = source.name
    assert len(seen) >= 10


def test_the_six_robot_scenario_is_short():
    assert len((SCENARIO_SOURCES / "paper_six_robots.toml").read_text().splitlines()) < 60


def test_a_ring_formation_puts_the_robots_equally_spaced_at_its_radius():
    robots = formation({"radius": 3.95, "start_angle": 90.0}, {"robots": 6}, "test")
    assert list(robots) == [f"ugv{i}" for i in range(1, 7)]
    xy = np.array([[r["parameters"]["x0"], r["parameters"]["y0"]] for r in robots.values()])
    assert np.allclose(np.hypot(xy[:, 0], xy[:, 1]), 3.95, atol=1e-12)
    assert np.allclose(xy[0], [0.0, 3.95], atol=1e-12)  # ugv1 at 90 deg
    angles = np.unwrap(np.arctan2(xy[:, 1], xy[:, 0]))
    assert np.allclose(np.diff(angles), 2 * math.pi / 6, atol=1e-12)
    assert all(r["fmu"] == "Ugv.fmu" for r in robots.values())


def test_a_table_of_poses_and_common_parameters():
    robots = formation({"poses": [[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]], "parameters": {"a_max": 0.5}, "count": 3},
                       {}, "test")
    assert robots["ugv2"]["parameters"] == {"a_max": 0.5, "x0": 3.0, "y0": 4.0}


@pytest.mark.parametrize("table, counts, message", [
    ({"radius": 3.95}, {}, "the robot count None"),
    ({"radius": -1.0}, {"robots": 3}, "radius = -1.0: must be a finite number > 0"),
    ({"radius": 3.0, "poses": [[0, 0]] * 3}, {"robots": 3}, "either poses or radius"),
    ({"poses": [[0, 0]] * 2}, {"robots": 3}, "poses must list 3 positions"),
    ({"radius": 3.0, "spacing": 1.0}, {"robots": 3}, "unknown key 'spacing'"),
    ({"radius": 3.0, "start_angle": "north"}, {"robots": 3}, "start_angle = 'north'"),
])
def test_formation_errors_name_the_entry(table, counts, message):
    with pytest.raises(ScenarioError, match=message):
        formation(table, counts, "scenario.toml: formation")


def test_the_base_every_scenario_extends_stays_at_rest(built_fmus, tmp_path):
    """robots_at_rest: no command reaches the robots, so nothing may move: the payload within 0.1 mm of its
    start over 10 s, the robots where the formation put them."""
    from balloon_app.build import pack_source
    from orchestrator.results import read_results
    from orchestrator.run import RunOptions, run

    ssp = pack_source(SCENARIO_SOURCES / "robots_at_rest.toml", built_fmus["BalloonPlant"].parent, tmp_path / "r.ssp")
    result = run(ssp, RunOptions(out=tmp_path / "run"))
    assert result.status == "completed", result.error
    d = read_results(tmp_path / "run")
    for axis in "xyz":
        assert np.ptp(d[f"plant.payload.{axis}"]) < 1e-4
    assert d["ugv2.true_x"][-1] == pytest.approx(3.95 * math.cos(2 * math.pi / 3), abs=1e-9)
