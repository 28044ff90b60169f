"""Instances kept between runs (orchestrator.fmu.InstancePool, a campaign worker's) and the recorder's copy of its
rows in memory (orchestrator.recording): neither may change a run's results.

Expectations are independent of the code under test: a fresh process-free run of the same scenario (new
instances, results.csv read back from disk) is the reference, compared bit for bit.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from orchestrator.fmu import InstancePool
from orchestrator.master import Simulation
from orchestrator.recording import CsvRecorder
from orchestrator.results import read_results
from orchestrator.run import RunOptions, load_scenario, run

from .test_campaign import SCENARIO
from .test_run_and_cli import write_toml

#: Columns measured on the wall clock (the MPC's solve time): they differ between any two runs.
WALL_CLOCK_COLUMNS = ("mpc.solve_time",)

FAILING = SCENARIO  # a ramp into a counter, and Failing.fmu (bad.fail_at: the time it fails at)


def _same_results(a: dict, b: dict) -> None:
    """Every column of ``a`` and ``b`` equal to the bit (NaN where NaN), the wall-clock ones left out."""
    assert a.keys() == b.keys()
    for name in a:
        if name not in WALL_CLOCK_COLUMNS:
            assert np.array_equal(a[name], b[name], equal_nan=True), name


def test_a_run_through_the_pool_gives_the_results_of_fresh_instances(paper_ssp, tmp_path):
    """The closed loop's six native FMUs: run A with other parameter values, then run B through the same
    (reset) instances, against B on new instances; the pool holds one instance per component throughout."""
    pool = InstancePool()
    try:
        heavier = {"plant.payload.mass": 1.1, "plant.balloon.drag_coefficient": 0.6}
        first = run(paper_ssp, RunOptions(out=tmp_path / "a", stop_time=12.0, overrides=heavier, pool=pool))
        components = len(load_scenario(paper_ssp).components)
        assert first.status == "completed" and pool.idle() == components
        pooled = run(paper_ssp, RunOptions(out=tmp_path / "b", stop_time=12.0, pool=pool))
        assert pool.idle() == components  # taken again, not instantiated anew
        fresh = run(paper_ssp, RunOptions(out=tmp_path / "c", stop_time=12.0))
    finally:
        pool.close()
    assert pooled.status == fresh.status == "completed"
    _same_results(read_results(tmp_path / "b"), read_results(tmp_path / "c"))
    assert not np.array_equal(read_results(tmp_path / "a")["plant.payload.z"], read_results(tmp_path / "c")["plant.payload.z"])


def test_a_failed_run_gives_no_instance_back_and_the_next_one_starts_clean(tmp_path, mock_fmus):
    scenario = write_toml(tmp_path / "scenario.toml", mock_fmus, FAILING)
    pool = InstancePool()
    try:
        failed = run(scenario, RunOptions(out=tmp_path / "a", overrides={"bad.fail_at": 0.5}, pool=pool))
        assert failed.status == "failed" and pool.idle() == 0
        clean = run(scenario, RunOptions(out=tmp_path / "b", overrides={"bad.fail_at": 100.0}, pool=pool))
        again = run(scenario, RunOptions(out=tmp_path / "c", overrides={"bad.fail_at": 100.0}, pool=pool))
        assert pool.idle() == 3
        fresh = run(scenario, RunOptions(out=tmp_path / "d", overrides={"bad.fail_at": 100.0}))
    finally:
        pool.close()
    assert clean.status == again.status == fresh.status == "completed"
    _same_results(read_results(tmp_path / "c"), read_results(tmp_path / "d"))


def test_an_fmu_file_that_changed_is_read_and_instantiated_anew(tmp_path, mock_fmus):
    path = tmp_path / "Ramp.fmu"
    shutil.copy(mock_fmus["Ramp"], path)
    pool = InstancePool()
    first = pool.fmu(path)
    assert pool.fmu(path) is first
    shutil.copy(mock_fmus["Counter"], path)
    os.utime(path, ns=(first.signature()[2] + 10**9,) * 2)
    changed = pool.fmu(path)
    assert changed is not first and "u" in changed.variables and "slope" not in changed.variables


def _recorded_run(scenario: Path, recorder: CsvRecorder) -> None:
    sim = Simulation(load_scenario(scenario))
    sim.add_observer(recorder)
    sim.initialize()
    while sim.time_ns < sim.scenario.stop_ns:
        sim.step()
    sim.close()
    recorder.close()


@pytest.mark.parametrize("memory_cells", [10**6, 50, 0])
def test_rows_kept_in_memory_only_reach_the_file_unchanged_once_they_outgrow_it(tmp_path, mock_fmus, memory_cells):
    """A recorder that keeps its rows in memory only writes no file while they fit, and the very file of a plain
    recorder once they do not (at the start, half-way, never); its copy equals the file read back."""
    scenario = write_toml(tmp_path / "scenario.toml", mock_fmus, FAILING.replace('fmu = "Failing.fmu"', 'fmu = "Typed.fmu"'))
    plain = CsvRecorder(tmp_path / "plain" / "results.csv")
    _recorded_run(scenario, plain)
    kept = CsvRecorder(tmp_path / "kept" / "results.csv", memory_cells=memory_cells, in_memory_only=True)
    _recorded_run(scenario, kept)
    reference = read_results(tmp_path / "plain")
    if memory_cells >= 10**6:
        assert not (tmp_path / "kept" / "results.csv").exists()
        _same_results(kept.recorded(), reference)
    else:
        assert kept.recorded() is None
        assert (tmp_path / "kept" / "results.csv").read_bytes() == (tmp_path / "plain" / "results.csv").read_bytes()
    _same_results(plain.recorded(), reference)
    assert any(reference["bad.count_out"] > 0)  # an Integer column, kept exactly


def test_the_verdict_and_metrics_of_a_run_use_the_rows_it_recorded(paper_ssp, tmp_path):
    result = run(paper_ssp, RunOptions(out=tmp_path / "run", stop_time=10.0))
    _same_results(result.recorded, read_results(tmp_path / "run"))
    assert result.results(tmp_path / "run") is result.recorded
