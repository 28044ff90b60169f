"""Our master against libcosim on the same FMUs, in one run:

1. the paper's closed-loop scenario (the .ssp archive from `cosim build`), 40 s;
2. the per-step overhead of the master with trivial FMUs (a ramp feeding a chain of counters).

    python bench/master_vs_libcosim.py
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import REPO, ensure_built, median, quiet_libcosim  # noqa: E402

BASE_STEP = 0.05


def ours_on_ssp(path: Path, stop: float) -> float:
    from orchestrator.master import Simulation
    from orchestrator.run import load_scenario

    sim = Simulation(load_scenario(path))
    sim.initialize()
    started = time.perf_counter()
    while sim.time_ns < stop * 1e9:
        sim.step()
    wall = time.perf_counter() - started
    sim.close()
    return wall


def libcosim_on_ssp(path: Path, stop: float) -> float:
    from libcosimpy.CosimExecution import CosimExecution

    execution = CosimExecution.from_ssp_file(str(path), step_size=int(BASE_STEP * 1e9))
    execution.step()  # initialise outside the timing, as for ours
    started = time.perf_counter()
    execution.simulate_until(int(stop * 1e9))
    return time.perf_counter() - started


def trivial_chain(folder: Path, length: int):
    from orchestrator.scenario import Component, Connection, Endpoint, Scenario

    sys.path.insert(0, str(REPO))
    from tests.support import build_scripts

    mocks = REPO / "tests" / "mock_fmus"
    built = build_scripts([mocks / "Ramp.py", mocks / "Counter.py"], folder)
    ramp, counter = built["Ramp"], built["Counter"]
    components = [Component("ramp", ramp)] + [Component(f"c{i}", counter) for i in range(length)]
    connections = [Connection(Endpoint("ramp", "y"), Endpoint("c0", "u"))]
    connections += [Connection(Endpoint(f"c{i}", "last_u"), Endpoint(f"c{i + 1}", "u")) for i in range(length - 1)]
    return Scenario("chain", tuple(components), tuple(connections), int(BASE_STEP * 1e9))


def per_step_ours(scenario, steps: int) -> float:
    from orchestrator.master import Simulation

    sim = Simulation(scenario)
    sim.initialize()
    started = time.perf_counter()
    for _ in range(steps):
        sim.step()
    wall = time.perf_counter() - started
    sim.close()
    return wall / steps * 1e6


def per_step_libcosim(scenario, steps: int) -> float:
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimSlave import CosimLocalSlave

    execution = CosimExecution.from_step_size(int(BASE_STEP * 1e9))
    index, refs = {}, {}
    for c in scenario.components:
        index[c.name] = execution.add_local_slave(CosimLocalSlave(fmu_path=str(c.fmu), instance_name=c.name))
        refs[c.name] = {v.name.decode(): v.reference for v in execution.slave_variables(index[c.name])}
    for c in scenario.connections:
        execution.connect_real_variables(index[c.source.component], refs[c.source.component][c.source.variable],
                                         index[c.target.component], refs[c.target.component][c.target.variable])
    execution.step()
    started = time.perf_counter()
    execution.step(steps)
    return (time.perf_counter() - started) / steps * 1e6


def main() -> int:
    quiet_libcosim()
    build = ensure_built()
    archive = build / "scenarios" / "paper_closed_loop.ssp"
    stop = 40.0
    ours = median([ours_on_ssp(archive, stop) for _ in range(3)])
    theirs = median([libcosim_on_ssp(archive, stop) for _ in range(3)])
    print(f"paper scenario ({archive.name}, {stop:g} s, base step {BASE_STEP} s): "
          f"ours {ours:.2f} s wall, libcosim {theirs:.2f} s wall, ratio ours/libcosim {ours / theirs:.2f}")
    with tempfile.TemporaryDirectory() as folder:
        scenario = trivial_chain(Path(folder), 4)
        steps = 2000
        ours_step = median([per_step_ours(scenario, steps) for _ in range(3)])
        theirs_step = median([per_step_libcosim(scenario, steps) for _ in range(3)])
    print(f"per base step, 5 trivial pythonfmu FMUs, 4 connections: ours {ours_step:.0f} us, "
          f"libcosim {theirs_step:.0f} us, ratio ours/libcosim {ours_step / theirs_step:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
