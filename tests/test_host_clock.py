"""The hosts' clock: many masters pass communication points accumulated in floating point (t += h gives
4.99999999999999 for 5). Every FMU must then give the trajectory it gives under `cosim run`, whose times
are exact multiples of the step (integer nanoseconds). The master here is written with fmpy alone, Jacobi
as the scenarios declare, keeping time as such hosts do; an FMU that compared a switching time exactly
switched one step late (Case 1 moved the payload 9.3 cm differently)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from balloon_app.build import pack_source
from balloon_app.library import SCENARIO_SOURCES
from orchestrator.results import read_results
from orchestrator.run import RunOptions, load_scenario, run


PAYLOAD = [f"plant.payload.{a}" for a in "xyz"]
#: The native FMUs' tolerance on switching times, of the last step (fmus/native/c/cosim_fmu.h).
EVENT_TOLERANCE = float(re.search(r"#define EVENT_TOLERANCE (\S+)", (Path(__file__).resolve().parent.parent / "fmus" /
                                  "native" / "c" / "cosim_fmu.h").read_text()).group(1))


class AccumulatingHost:
    """A Jacobi master on fmpy that keeps time as ``t += h`` in floating point."""

    def __init__(self, scenario):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        self.scenario, self.slaves, self.refs = scenario, {}, {}
        for c in scenario.components:
            md = read_model_description(str(c.fmu))
            slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(c.fmu)),
                              modelIdentifier=md.coSimulation.modelIdentifier, instanceName=c.name)
            slave.instantiate()
            self.slaves[c.name] = slave
            self.refs[c.name] = {v.name: (v.valueReference, v.type) for v in md.modelVariables}
            for name, value in c.parameters.items():
                self.set(c.name, name, value)
            slave.setupExperiment(startTime=0.0)

    def set(self, component: str, name: str, value) -> None:
        reference, kind = self.refs[component][name]
        slave = self.slaves[component]
        {"Real": slave.setReal, "Integer": slave.setInteger, "Boolean": slave.setBoolean,
         "String": lambda r, v: slave.setString(r, [str(x) for x in v])}[kind]([reference], [value])

    def get(self, component: str, name: str):
        reference, kind = self.refs[component][name]
        slave = self.slaves[component]
        return {"Real": slave.getReal, "Integer": slave.getInteger, "Boolean": slave.getBoolean,
                "String": slave.getString}[kind]([reference])[0]

    def exchange(self) -> None:
        values = [(c, self.get(c.source.component, c.source.variable)) for c in self.scenario.connections]
        for connection, value in values:
            self.set(connection.target.component, connection.target.variable, value)

    def run(self, stop: float, recorded: list[str]) -> tuple[np.ndarray, np.ndarray]:
        for slave in self.slaves.values():
            slave.enterInitializationMode()
        for _ in range(2):
            self.exchange()
        for slave in self.slaves.values():
            slave.exitInitializationMode()
        h = self.scenario.base_step_ns / 1e9
        t, times, rows = 0.0, [0.0], [[self.get(*name.split(".", 1)) for name in recorded]]
        while t < stop - 0.5 * h:
            self.exchange()
            for slave in self.slaves.values():
                slave.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            t += h  # as such hosts do: the error accumulates
            times.append(t)
            rows.append([self.get(*name.split(".", 1)) for name in recorded])
        for slave in self.slaves.values():
            slave.terminate()
            slave.freeInstance()
        return np.array(times), np.array(rows)


def accumulating_run(scenario, stop: float, recorded: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """The times and the ``recorded`` values of ``scenario`` run to ``stop`` by an AccumulatingHost."""
    return AccumulatingHost(scenario).run(stop, recorded)


@pytest.mark.parametrize("name, stop", [("case1", 12.0), ("paper_closed_loop", 12.0), ("paper_wind", 8.0)])
def test_an_accumulating_host_gives_the_trajectory_of_cosim_run(name, stop, built_fmus, tmp_path):
    ssp = pack_source(SCENARIO_SOURCES / f"{name}.toml", built_fmus["BalloonPlant"].parent, tmp_path / f"{name}.ssp")
    run(ssp, RunOptions(out=tmp_path / "exact", stop_time=stop))
    exact = read_results(tmp_path / "exact")
    times, rows = accumulating_run(load_scenario(ssp), stop, PAYLOAD)
    drift = np.abs(times - exact["time"]).max()
    assert 0 < drift < EVENT_TOLERANCE * 0.05  # the host's clock did drift, by far less than the tolerance
    expected = np.column_stack([exact[n] for n in PAYLOAD])
    assert rows.shape == expected.shape
    difference = np.abs(rows - expected).max()
    assert difference < 1e-6, f"{name}: the payload differs by {difference:.3g} m under an accumulating host"


def test_the_profile_switches_at_the_same_step_under_an_accumulating_host(built_fmus, tmp_path):
    """Profile.fmu alone: a table row at 5 s, communication points accumulated from 0.05 s steps (the 100th is
    5 - 1.8e-14): its output at that point is the new row's, as under exact multiples."""
    from orchestrator.scenario import Component, Scenario

    table = "0 0 0 0 0 0 0; 5 1 1 1 1 1 1; 10 0 0 0 0 0 0"
    scenario = Scenario(name="profile", components=(Component("profile", built_fmus["Profile"], parameters={
        "mode": "table", "table.quantity": "acceleration", "table": table}),), connections=(),
        base_step_ns=50_000_000, stop_ns=6_000_000_000)
    times, rows = accumulating_run(scenario, 6.0, ["profile.ugv1.ax"])
    k = int(np.argmin(np.abs(times - 5.0)))
    assert times[k] != 5.0  # the host's clock is off
    assert rows[k - 1, 0] == 0.0 and rows[k, 0] == 1.0
