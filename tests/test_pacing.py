"""Real-time pacing: an absolute schedule (no drift), lateness and missed deadlines reported,
and the base-step override. Wall-clock bounds are wide: these machines are shared."""

from __future__ import annotations

import time

import pytest

from orchestrator.errors import ScenarioError
from orchestrator.pacing import RealTimePacer
from orchestrator.results import read_results
from orchestrator.run import RunOptions, run

from .test_run_and_cli import SIMPLE, write_toml


def test_a_late_step_is_caught_up_without_drift():
    """Step 5 works 9.5 periods of 10 ms. On the absolute schedule the later steps catch up, and 20 steps
    take 0.2 s; a relative schedule (a full period after each step) would take 0.295 s. Steps 5 to 12
    are released more than a period past their deadlines (missed); the rest are on time."""
    pacer = RealTimePacer(factor=1.0, base_step=0.01)
    pacer.start()
    started = time.perf_counter()
    for k in range(1, 21):
        if k == 5:
            time.sleep(0.095)
        pacer.wait_for(k * 0.01)
    elapsed = time.perf_counter() - started
    assert 0.2 <= elapsed < 0.26
    assert 7 <= pacer.missed <= 9  # 8 unless the machine stalls by several ms
    summary = pacer.summary()
    assert summary["lateness_max_s"] >= 0.08 and summary["lateness_max_at_s"] == pytest.approx(0.05)
    assert summary["steps"] == 20 and summary["lateness_median_s"] < 0.01


def test_real_time_run_follows_the_wall_clock(tmp_path, mock_fmus):
    scenario = write_toml(tmp_path / "s.toml", mock_fmus, SIMPLE)
    started = time.perf_counter()
    result = run(scenario, RunOptions(out=tmp_path / "rt", real_time=2.0))  # 1 s simulated at twice real time
    elapsed = time.perf_counter() - started
    assert result.status == "completed"
    assert elapsed >= 0.5
    paced = result.metadata["real_time"]
    assert paced["steps"] == 20 and paced["real_time_factor_target"] == 2.0
    assert paced["missed_deadlines"] == 0 and paced["work_max_s"] < 0.025


def test_base_step_override_changes_every_component_without_its_own_step(tmp_path, mock_fmus):
    scenario = write_toml(tmp_path / "s.toml", mock_fmus, SIMPLE)
    run(scenario, RunOptions(out=tmp_path / "fine", base_step=0.01))
    t = read_results(tmp_path / "fine")["time"]
    assert len(t) == 101 and t[1] == pytest.approx(0.01)


def test_base_step_that_a_component_step_is_not_a_multiple_of_is_refused(tmp_path, mock_fmus):
    body = SIMPLE.replace('fmu = "Counter.fmu"', 'fmu = "Counter.fmu"\nstep = 0.1')
    scenario = write_toml(tmp_path / "s.toml", mock_fmus, body)
    with pytest.raises(ScenarioError, match="component 'c' steps every 0.1 s"):
        run(scenario, RunOptions(out=tmp_path / "bad", base_step=0.03))
