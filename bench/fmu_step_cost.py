"""doStep cost of each FMU at a 0.05 s communication step through fmpy (Mpc's averaged over its samples, one a
second, and the steps that hold between them), and the wall time of 60 s of plant + 3 UGVs under fmpy (our master)
and under libcosim.

    python bench/fmu_step_cost.py
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import ensure_built, median, quiet_libcosim, timed  # noqa: E402

DT = 0.05
STEPS = 200


def fmi_step_cost(path: Path, inputs: dict) -> float:
    """Median microseconds per set-inputs + doStep + get-outputs cycle under fmpy."""
    from orchestrator.fmu import Fmu

    fmu = Fmu(path)
    instance = fmu.instantiate("bench")
    instance.setup_experiment(0.0)
    instance.enter_initialization_mode()
    instance.exit_initialization_mode()
    outputs = [v.valueReference for v in fmu.model_description.modelVariables if v.causality == "output" and v.type == "Real"]
    refs = [instance.value_reference(n) for n in inputs]
    values = list(inputs.values())
    t = [0.0]

    def cycle():
        for _ in range(STEPS):
            instance.set_typed("Real", refs, values)
            instance.do_step(t[0], DT)
            instance.get_typed("Real", outputs)
            t[0] += DT

    cost = median(timed(cycle, 3)) / STEPS * 1e6
    instance.terminate()
    instance.free()
    fmu.cleanup()
    return cost


def plant_and_ugvs_60s(build: Path) -> tuple[float, float]:
    """Wall seconds for 60 s of plant + 3 UGVs (Case 1 motion): (our master, libcosim)."""
    from dataclasses import replace

    from orchestrator.master import Simulation
    from orchestrator.run import load_scenario

    scenario = load_scenario(build / "scenarios" / "paper_closed_loop.ssp")
    components = tuple(replace(c, parameters={**c.parameters}) for c in scenario.components if c.name != "mpc")
    connections = tuple(c for c in scenario.connections if "mpc" not in (c.source.component, c.target.component))
    open_loop = replace(scenario, components=components, connections=connections)
    sim = Simulation(open_loop)
    sim.initialize()
    for i in (1, 2, 3):
        sim.instances[f"ugv{i}"].set_values({"ax": 0.02})
    started = time.perf_counter()
    for _ in range(int(60 / DT)):
        sim.step()
    ours = time.perf_counter() - started
    sim.close()

    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimSlave import CosimLocalSlave

    quiet_libcosim()
    execution = CosimExecution.from_step_size(int(DT * 1e9))
    index, refs = {}, {}
    for c in components:
        index[c.name] = execution.add_local_slave(CosimLocalSlave(fmu_path=str(c.fmu), instance_name=c.name))
        refs[c.name] = {v.name.decode(): v.reference for v in execution.slave_variables(index[c.name])}
        for name, value in c.parameters.items():
            execution.real_initial_value(index[c.name], refs[c.name][name], float(value))
    for i in (1, 2, 3):
        execution.real_initial_value(index[f"ugv{i}"], refs[f"ugv{i}"]["ax"], 0.02)
    for c in connections:
        execution.connect_real_variables(index[c.source.component], refs[c.source.component][c.source.variable],
                                         index[c.target.component], refs[c.target.component][c.target.variable])
    started = time.perf_counter()
    execution.simulate_until(int(60e9))
    theirs = time.perf_counter() - started
    return ours, theirs


#: Each FMU with inputs that make it move (Mpc: a balloon and payload aloft over a ring of robots).
CASES = {"BalloonPlant": {"ugv1.vx": 0.01}, "Ugv": {"ax": 0.01},
         "Mpc": {"balloon.z": 3.0, "payload.z": 0.4, "payload.x": 0.01, "ugv1.x": 3.5, "ugv2.x": -1.75, "ugv2.y": 3.03,
                 "ugv3.x": -1.75, "ugv3.y": -3.03}}


def main() -> int:
    build = ensure_built()
    fmus = build / "fmus"
    print(f"doStep cost at a {DT} s communication step (set inputs + doStep + get every Real output), median us:")
    for name, inputs in CASES.items():
        print(f"  {name:14s} {fmi_step_cost(fmus / f'{name}.fmu', inputs):10.1f}")
    ours, theirs = plant_and_ugvs_60s(build)
    print(f"60 s of plant + 3 UGVs at {DT} s: our master (fmpy) {ours:.2f} s wall, libcosim {theirs:.2f} s wall, "
          f"ratio ours/libcosim {ours / theirs:.2f}, real-time factor (ours) {60 / ours:.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
