"""doStep cost of each FMU at a 0.05 s communication step (Mpc's also against its Python core called directly:
the cost of FMI and pythonfmu), and the wall time of 60 s of plant + 3 UGVs under fmpy (our master) and under
libcosim.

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


def direct_step_cost(component, inputs: dict) -> float:
    """Median microseconds per cycle of the same component core, without FMI."""
    component.initialize()
    outputs = [v.name for v in component.variables if v.causality == "output"]
    t = [0.0]

    def cycle():
        for _ in range(STEPS):
            for name, value in inputs.items():
                component.set(name, value)
            component.step(t[0], DT)
            for name in outputs:
                component.get(name)
            t[0] += DT

    return median(timed(cycle, 3)) / STEPS * 1e6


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


def main() -> int:
    from cosim.fmi.controller_component import ControllerComponent

    build = ensure_built()
    fmus = build / "fmus"
    cases = [
        ("BalloonPlant", None, {"ugv1.vx": 0.01}),  # native: no Python core to compare with
        ("Ugv", None, {"ax": 0.01}),
        ("Mpc", ControllerComponent(), {"payload.x": 0.01, "ugv1.x": 3.5, "ugv2.y": 3.0}),
    ]
    print(f"doStep cost at a {DT} s communication step (set inputs + doStep + get every Real output), median us:")
    print(f"{'FMU':14s} {'fmpy+FMI':>10s} {'direct':>10s} {'FMI/direct':>11s}")
    for name, component, inputs in cases:
        fmi = fmi_step_cost(fmus / f"{name}.fmu", inputs)
        if component is None:
            print(f"{name:14s} {fmi:10.1f} {'native':>10s} {'':>11s}")
            continue
        direct = direct_step_cost(component, inputs)
        print(f"{name:14s} {fmi:10.1f} {direct:10.1f} {fmi / direct:11.2f}")
    ours, theirs = plant_and_ugvs_60s(build)
    print(f"60 s of plant + 3 UGVs at {DT} s: our master (fmpy) {ours:.2f} s wall, libcosim {theirs:.2f} s wall, "
          f"ratio ours/libcosim {ours / theirs:.2f}, real-time factor (ours) {60 / ours:.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
