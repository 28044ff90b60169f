"""SSP 1.0 archives: written as other tools read them, and run alike in our master and in libcosim."""

from __future__ import annotations

import numpy as np
import pytest

from orchestrator.master import Simulation
from orchestrator.run import load_scenario
from orchestrator.ssp import locate_ssd, read_ssd
from orchestrator.toml_scenario import load_toml_scenario

from .support import both_masters_with_events

PAPER = __import__("pathlib").Path(__file__).resolve().parent.parent / "balloon_app" / "scenarios" / "paper_closed_loop.toml"


def test_packed_archive_reads_back_as_the_same_scenario(paper_ssp, built_fmus, tmp_path):
    from balloon_app.library import model_library

    from .support import build_folder

    source = load_toml_scenario(PAPER, model_library(build_folder(built_fmus, tmp_path)))  # its formation, templates
    ssd = locate_ssd(paper_ssp)
    packed = read_ssd(ssd)
    assert [c.name for c in packed.components] == [c.name for c in source.components]
    assert [c.fmu.name for c in packed.components] == [c.fmu.name for c in source.components]
    assert [c.parameters for c in packed.components] == [c.parameters for c in source.components]
    assert [packed.step_of(c.name) for c in packed.components] == [source.step_of(c.name) for c in source.components]
    assert packed.connections == source.connections
    assert (packed.base_step_ns, packed.stop_ns, packed.algorithm) == (source.base_step_ns, source.stop_ns, "jacobi")


def test_archive_follows_the_ssp_schema(paper_ssp):
    from fmpy.ssp.ssd import read_ssd as fmpy_read_ssd

    ssd = fmpy_read_ssd(str(paper_ssp), validate=True)
    assert sorted(e.name for e in ssd.system.elements) == ["mpc", "plant", "ugv1", "ugv2", "ugv3"]


def test_orchestrator_and_libcosim_agree_on_the_paper_scenario(paper_ssp):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver

    names = ["payload.x", "payload.y", "payload.z", "payload.dphi", "tether1.tension", "balloon.theta"]
    execution = CosimExecution.from_ssp_file(str(paper_ssp), step_size=int(0.05e9))
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    index = {i.name.decode(): i.index for i in execution.slave_infos()}
    refs = {v.name.decode(): v.reference for v in execution.slave_variables(index["plant"])}
    sim = Simulation(load_scenario(paper_ssp))
    sim.initialize()
    theirs, ours = [], []
    for _ in range(800):  # the paper's 40 s: every reference change, 40 controller samples
        assert execution.step()
        theirs.append(observer.last_real_values(index["plant"], [refs[n] for n in names]))
        sim.step()
        ours.append(list(sim.instances["plant"].get_values(names).values()))
    sim.close()
    theirs, ours = np.array(theirs), np.array(ours)
    assert np.ptp(ours[:, 2]) > 0.01  # the payload was lifted
    scale = np.abs(theirs).max(axis=0) + 1e-12
    # Not bit-identical: the MPC's iterative QP solver (OSQP, tolerance 1e-5) turns round-off differences
    # of the BLAS kernels (libcosim calls the FMUs from its worker threads) into ~1e-9 relative differences.
    assert (np.abs(theirs - ours).max(axis=0) / scale).max() < 1e-7
    assert np.abs(theirs[:, :3] - ours[:, :3]).max() < 1e-9  # the payload trajectory [m] (measured: ~5e-14)


def test_fmpy_ssp_runs_the_archive_unchanged(paper_ssp):
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import read_ssd as fmpy_read_ssd

    # fmpy ignores parameter bindings: pass the archive's own values as its parameter_set.
    class ParameterSet:
        parameters = []

    class Parameter:
        def __init__(self, name, value, kind):
            self.name, self.value, self.type = name, value, kind

    for element in fmpy_read_ssd(str(paper_ssp)).system.elements:
        for binding in element.parameterBindings:
            for values in binding.parameterValues:
                ParameterSet.parameters += [Parameter(f"{element.name}.{p.name}", p.value, p.type) for p in values.parameters]
    result = simulate_ssp(str(paper_ssp), stop_time=3.0, step_size=0.05, parameter_set=ParameterSet)
    assert np.all(np.isfinite(result["plant.payload.z"]))
    # against our master on the same archive: fmpy's steps the elements one after the other (Gauss-Seidel in
    # document order), ours is Jacobi, so a command reaches the robots a base step apart; over the first 3 s of
    # the lift-off that leaves the robots a few cm apart (measured: 3.1 cm)
    from orchestrator.results import read_results
    from orchestrator.run import RunOptions, run

    out = paper_ssp.parent / "ours_3s"
    assert run(paper_ssp, RunOptions(out=out, stop_time=3.0, overwrite=True)).status == "completed"
    ours = read_results(out)
    for name in ("ugv1.x", "ugv2.x", "ugv2.y", "ugv3.y"):
        assert result[name][-1] == pytest.approx(ours[name][-1], abs=0.05)
    assert abs(result["ugv2.y"][-1] - 3.4208) > 0.01  # both moved: the MPC acted


EVENTS = """
defaults:
  model: c
  variable: u
events:
  - time: 0.3
    action: override
    value: 7.0
  - time: 0.6
    action: bias
    value: 100.0
  - time: 0.8
    action: reset
end: 1.0
"""


def test_event_file_drives_our_master_and_libcosim_alike(mock_fmus, tmp_path):
    events_file = tmp_path / "events.yaml"
    events_file.write_text(EVENTS)
    fmus = {"ramp": mock_fmus["Ramp"], "c": mock_fmus["Counter"]}
    ours, theirs = both_masters_with_events(fmus, [("ramp.y", "c.u")], events_file, 20, ("c", "last_u"))
    assert ours == pytest.approx(theirs, abs=1e-12)
    assert 7.0 in ours and any(u > 100 for u in ours)  # the events took effect
