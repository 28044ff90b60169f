"""A robot that stops dead (Ugv.fmu's input hold, set by an event): the event in both masters, the MPC finding
the robot and planning around it, and the shipped six-robot scenario keeping its payload aloft."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from .support import both_masters_with_events

SCENARIOS = Path(__file__).resolve().parent.parent / "balloon_app" / "scenarios"
STOP_EVENTS = SCENARIOS / "events" / "one_robot_stops.yaml"
HOLD_EVENTS = """
defaults:
  model: ugv
  action: override
events:
  - time: 0.0
    variable: ax
    value: 0.08
  - time: 1.0
    variable: hold
    value: true
end: 2.0
"""


def test_a_hold_event_stops_a_ugv_in_our_master_and_in_libcosim_alike(built_fmus, tmp_path):
    """x = a t^2 / 2 until the hold at 1 s (0.04 m), then no motion, the same in both masters."""
    events_file = tmp_path / "hold.yaml"
    events_file.write_text(HOLD_EVENTS)
    ours, theirs = both_masters_with_events({"ugv": built_fmus["Ugv"]}, [], events_file, 40, ("ugv", "x"))
    assert ours == pytest.approx(theirs, abs=1e-12)
    assert ours[19] == pytest.approx(0.5 * 0.08 * 1.0**2, abs=1e-12)  # at 1 s
    assert max(ours[19:]) - min(ours[19:]) <= 1e-12  # held from 1 s


@pytest.mark.parametrize("value, action", [(1, "override"), ("yes", "override"), (True, "bias")])
def test_a_hold_event_needs_an_override_with_true_or_false(built_fmus, value, action):
    from orchestrator.errors import ScenarioError
    from orchestrator.events import Event, EventFile, check_event_targets
    from orchestrator.scenario import Endpoint

    from fmpy import read_model_description

    variables = {v.name: v for v in read_model_description(str(built_fmus["Ugv"])).modelVariables}
    events = EventFile((Event(0, Endpoint("ugv", "hold"), action, value),), None)
    with pytest.raises(ScenarioError, match="ugv.hold .*Boolean"):
        check_event_targets(events, {"ugv": variables})
    check_event_targets(EventFile((Event(0, Endpoint("ugv", "hold"), "override", True),), None), {"ugv": variables})


@pytest.mark.parametrize("measured, found", [
    ([[0.05, 0.0], [0.0, 0.0], [0.0, 0.04]], [1]),  # robot 2 planned at 0.05 m/s, standing
    ([[0.05, 0.0], [0.0, 0.031], [0.0, 0.04]], []),  # 0.019 m/s slow: within stall_speed of the plan
    ([[0.05, 0.0], [0.0, 0.024], [0.0, 0.04]], [1]),  # 0.026 m/s slow, under half the plan
    ([[0.0, 0.0], [0.0, 0.05], [0.0, 0.0]], [0, 2]),  # two stopped
    ([[0.08, 0.0], [0.0, 0.05], [0.0, 0.06]], []),  # faster than planned: not a stop
    ([[0.02, 0.0], [0.0, 0.05], [0.0, 0.04]], [0]),  # 0.03 m/s slow, under half the plan
    ([[0.05, 0.0], [0.0, 0.05], [0.0, 0.0]], [2]),  # standing still where the plan had 0.04 m/s
])
def test_a_robot_slower_than_its_plan_is_found_stopped_and_the_payload_held_there(stall_controller, measured, found):
    """The C controller's stall check (csrc/mpc_controller.c, cosim_mpc_check_stalls) against planned
    velocities put in its memory."""
    controller = stall_controller
    core, layout = controller.core, controller.model.layout
    core.memory[:] = 0.0

    def state(velocities) -> np.ndarray:
        x = np.zeros(layout.size)
        for i, (vx, vy) in enumerate(velocities):
            x[layout.ugv_index(i, "vx")], x[layout.ugv_index(i, "vy")] = vx, vy
        return x

    def expect(velocities) -> None:
        core.view("planned_velocities")[:] = np.ravel(velocities)
        core.view("have_velocities")[0] = 1.0

    core.check_stalls(state(np.zeros((3, 2))), np.zeros(3))
    assert controller.stopped_robots() == []  # no plan yet: nothing to compare
    expect([[0.05, 0.0], [0.0, 0.05], [0.0, 0.04]])
    payload = np.array([0.4, -0.4, 0.35])
    core.check_stalls(state(measured), payload)
    assert controller.stopped_robots() == found
    if found:
        np.testing.assert_array_equal(controller.hold_point(), payload)
        expect(np.zeros((3, 2)))
        core.check_stalls(state(np.zeros((3, 2))), payload + 1.0)
        assert controller.stopped_robots() == found  # latched
        np.testing.assert_array_equal(controller.hold_point(), payload)  # the first finding's
    else:
        assert controller.hold_point() is None


@pytest.fixture(scope="module")
def stall_controller():
    """A three-robot controller with stall_speed 0.02 m/s (its memory is reset by each test)."""
    from cosim.mpc.controller import MpcController, MpcSettings
    from cosim.parameters import PlantParams, UgvParams

    return MpcController(PlantParams(), UgvParams(), MpcSettings(stall_speed=0.02, code_generation=False))


def run_six_with_a_stop(fmus_for_robots, folder: Path, **overrides):
    from balloon_app.build import pack_source
    from balloon_app.library import model_library
    from orchestrator.run import RunOptions, run

    fmus = fmus_for_robots(6)
    archive = pack_source(SCENARIOS / "paper_six_robots.toml", fmus["Ugv"].parent, folder / "six.ssp")
    options = RunOptions(out=folder / "run", overrides=overrides, events=STOP_EVENTS, library=model_library())
    return run(archive, options)


def test_one_robot_of_six_stopping_dead_does_not_drop_the_payload(fmus_for_robots, tmp_path):
    """ugv4's wheels held from 12 s: the MPC finds it at the next sample and holds the payload where it was then;
    the payload never comes back to the ground, its string stays taut, no tether pulls more than twice the
    payload's weight, the held robot does not move and its tether goes slack; the payload stays within 0.45 m of
    the hold point, within 0.15 m after 20 s (bench/robot_count.py --part stop measures 0.10 m there; the
    five others do not quite bring it to rest, docs/results.md)."""
    from orchestrator.results import read_results

    result = run_six_with_a_stop(fmus_for_robots, tmp_path)
    # the run did not do its task (a robot stopped, the payload held short of the reference): an honest verdict
    assert result.status == "degraded", result.error
    assert "robot stopped" in result.verdict.reason and "from its reference" in result.verdict.reason
    d = read_results(tmp_path / "run")
    t = d["time"]
    found = t[np.argmax(d["mpc.status"] == 3)]
    assert set(d["mpc.status"]) == {0.0, 3.0} and 12.0 < found <= 13.05 + 1e-9
    assert np.all(d["mpc.status"][t > found] == 3)
    after = t >= 12.0
    assert np.all(d["plant.ground.normal_force"][after] == 0.0) and d["plant.payload.z"][after].min() > 0.2
    assert d["plant.payload.tension"][after].min() > 5.0  # the string carries the payload (9.8 N at rest)
    assert max(d[f"plant.tether{i}.tension"].max() for i in range(1, 7)) < 2 * 9.81
    assert np.ptp(d["ugv4.true_x"][after]) <= 1e-12 and np.ptp(d["ugv4.true_y"][after]) <= 1e-12
    at_finding = np.argmin(np.abs(t - np.floor(found)))
    hold = np.array([d[f"plant.payload.{a}"][at_finding] for a in "xyz"])
    distance = np.linalg.norm(np.column_stack([d[f"plant.payload.{a}"] for a in "xyz"]) - hold, axis=1)
    assert distance[t >= found].max() < 0.45 and distance[t >= 20.0].max() < 0.15
    assert np.all(d["plant.tether4.tension"][t >= 20.0] == 0.0)  # let go slack


@pytest.mark.parametrize("setting", ["stall_speed=1000.0", "stall_response=continue"])
def test_without_the_safe_stop_the_payload_comes_down(fmus_for_robots, tmp_path, setting):
    """Not finding the stopped robot (stall_speed 1e3): the others pull the payload down onto the ground (with the
    tethers' measured lengths the balloon stays above it; with the model's it was dragged below the ground).
    Finding it but tracking on (continue): the rest of the task is out of reach, and the payload is set down on
    the ground. Both runs end degraded: the payload is far from its reference."""
    from orchestrator.results import read_results

    name, value = setting.split("=")
    result = run_six_with_a_stop(fmus_for_robots, tmp_path, **{f"mpc.mpc.{name}": float(value) if name == "stall_speed"
                                                               else value})
    d = read_results(tmp_path / "run")
    assert result.status == "degraded", result.error
    assert "from its reference" in result.verdict.reason
    assert d["plant.ground.normal_force"][d["time"] >= 12.0].max() > 5.0
