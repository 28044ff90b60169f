"""Robot tethers in motion: rigid constraint drift, slack in the elastic model,
and the agreement of the two models for a stiff string."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.parameters import PlantParams, TetherParams, UgvParams
from cosim.profiles import RestToRestMove
from cosim.simulate import feedforward_command, simulate


def bounded_wiggle(t: float, _states) -> np.ndarray:
    """Each UGV follows A (1 - cos w t) along its own direction: bounded, |a| <= A w^2 < a_max."""
    amplitude, omega = 0.15, 0.5
    directions = np.array([[1.0, 0.0], [-np.cos(2.0), -np.sin(2.0)], [0.0, 1.0]])
    a = amplitude * omega**2 * np.cos(omega * t) * directions
    return np.column_stack([a, np.zeros(3)])


def test_rigid_constraint_residual_stays_below_a_micrometre_for_60_s(rigid_params, hanging_ring):
    result = simulate(rigid_params, UgvParams(), hanging_ring, bounded_wiggle, t_end=60.0)
    residual = np.column_stack([result[f"tether{i}.stretch"] for i in (1, 2, 3)])
    assert np.ptp(result["balloon.x"]) > 0.05  # the balloon really moved
    assert np.abs(residual).max() < 1e-6


def test_elastic_model_approaches_rigid_for_a_stiff_tether(hanging_ring):
    slow = feedforward_command([RestToRestMove((1.0, 0.0), 0.02, start=1.0, t_accel=4.0, t_coast=2.0)] * 3)
    stiff = PlantParams(tethers=TetherParams(model="elastic", stiffness=1e5, damping=200.0))
    rigid = PlantParams(tethers=TetherParams(model="rigid"))
    elastic_run = simulate(stiff, UgvParams(), hanging_ring, slow, t_end=25.0)
    rigid_run = simulate(rigid, UgvParams(), hanging_ring, slow, t_end=25.0)
    assert elastic_run["payload.x"][-1] > 0.25  # the manoeuvre moved the payload
    difference = np.column_stack([elastic_run[f"payload.{a}"] - rigid_run[f"payload.{a}"] for a in "xyz"])
    # Stretch under ~6 N at 1e5 N/m is 0.06 mm; allow 1 mm of dynamic difference.
    assert np.abs(difference).max() < 1e-3


def test_tether_goes_slack_when_its_ugv_dashes_towards_the_balloon(elastic_params, hanging_ring):
    # UGV 1 dashes 0.4 m inwards at up to 1 m/s (limits raised for the test), faster than the balloon follows.
    dash = RestToRestMove((-1.0, 0.0), amplitude=5.0, start=1.0, t_accel=0.2, t_coast=0.2)

    def command(t, _states):
        return np.array([[*dash.acceleration(t), 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])

    result = simulate(elastic_params, UgvParams(a_max=5.0), hanging_ring, command, t_end=8.0, dt=0.01)
    tension, stretch = result["tether1.tension"], result["tether1.stretch"]
    slack = stretch <= 0.0
    assert slack.sum() > 50  # slack for more than half a second
    assert np.all(tension[slack] == 0.0)  # exactly zero while slack
    assert tension.min() >= 0.0  # never pushes
    assert tension[-1] > 1.0  # taut again once the balloon has caught up
    assert tension[0] > 1.0


@pytest.mark.parametrize("model", ["elastic", "rigid"])
def test_tensions_are_reported_by_both_models(model, hanging_ring):
    params = PlantParams(tethers=TetherParams(model=model))
    result = simulate(params, UgvParams(), hanging_ring, lambda t, s: np.zeros((3, 3)), t_end=0.1)
    for i in (1, 2, 3):
        assert result[f"tether{i}.tension"][-1] > 0.0
