"""Helpers shared by the tests."""

from __future__ import annotations

from dataclasses import replace

from cosim.parameters import PlantParams

#: UGV ring radius [m] at which the default payload hangs ~0.43 m above the ground.
HANGING_RADIUS = 3.5


def conservative(params: PlantParams) -> PlantParams:
    """The same plant with every dissipative element switched off."""
    return replace(
        params,
        balloon=replace(params.balloon, drag_coefficient=0.0, rotational_damping=0.0),
        payload=replace(params.payload, drag_coefficient=0.0, tether_damping=0.0),
        tethers=replace(params.tethers, damping=0.0),
    )


def build_scripts(scripts, out):
    """Build pythonfmu slave scripts into ``out`` in a subprocess (see conftest.built_fmus); {name: path}."""
    import subprocess
    import sys
    from pathlib import Path

    code = (
        "import sys\nfrom pythonfmu.builder import FmuBuilder\n"
        "for script in sys.argv[2:]:\n    print(FmuBuilder.build_FMU(script, dest=sys.argv[1]))\n"
    )
    completed = subprocess.run([sys.executable, "-c", code, str(out), *map(str, scripts)], capture_output=True, text=True)
    if completed.returncode != 0:
        raise RuntimeError(completed.stderr)
    return {Path(p).stem: Path(p) for p in completed.stdout.split()}


def run_libcosim(fmu_path, instance: str, start_values: dict, outputs: list[str], t_end: float, dt: float,
                 inputs=None):
    """Run one FMU alone in libcosim; returns an array (steps + 1, len(outputs)) of the outputs after each step.

    ``inputs(t) -> {name: value}`` overrides inputs before each step (a manipulator), like fmpy's input table.
    """
    import numpy as np
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    step_ns = int(round(dt * 1e9))
    execution = CosimExecution.from_step_size(step_ns)
    index = execution.add_local_slave(CosimLocalSlave(fmu_path=str(fmu_path), instance_name=instance))
    refs = {v.name.decode(): v.reference for v in execution.slave_variables(index)}
    for name, value in start_values.items():
        if isinstance(value, str):
            execution.string_initial_value(index, refs[name], value)
        else:
            execution.real_initial_value(index, refs[name], float(value))
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    manipulator = CosimManipulator.create_override()
    execution.add_manipulator(manipulator)
    rows = []
    n_steps = int(round(t_end / dt))
    for k in range(n_steps):
        if inputs is not None:
            values = inputs(k * dt)
            manipulator.slave_real_values(index, [refs[n] for n in values], list(values.values()))
        if not execution.step():
            raise RuntimeError(f"libcosim step {k} failed: {execution.status()}")
        rows.append(observer.last_real_values(index, [refs[n] for n in outputs]))
    return np.array(rows)


def _fmu_build_module():
    """fmus/build.py as a module."""
    import importlib

    return importlib.import_module("fmus.build")


#: The FMUs `cosim build` makes as native C (fmus/build.py NATIVE), the one statement of that list.
NATIVE_FMUS: tuple[str, ...] = tuple(_fmu_build_module().NATIVE)


def build_folder(built_fmus: dict, where):
    """A build folder (as `cosim build` makes) whose fmus/ is the session's built FMUs: for $COSIM_BUILD_DIR."""
    from pathlib import Path

    folder = Path(where) / "build"
    folder.mkdir(exist_ok=True)
    link = folder / "fmus"
    if not link.exists():
        link.symlink_to(next(iter(built_fmus.values())).parent)
    return folder


def both_masters_with_events(fmus: dict, connections: list[tuple[str, str]], events_file, steps: int,
                             probe: tuple[str, str]) -> tuple[list[float], list[float]]:
    """One Real output, ``probe`` = (instance, variable), after each of ``steps`` base steps of 0.05 s, under our
    master and under libcosim, each playing ``events_file``; ``fmus``: instance name -> FMU path, Jacobi with
    ``connections`` ('a.y', 'b.u')."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    from orchestrator.events import EventPlayer, load_events
    from orchestrator.master import Simulation

    from .test_master import scenario

    sim = Simulation(scenario(fmus, {name: (name, None, {}) for name in fmus}, connections))
    sim.add_manipulator(EventPlayer(load_events(events_file)))
    sim.initialize()
    ours = []
    for _ in range(steps):
        sim.step()
        ours.append(sim.get(*probe))
    sim.close()

    execution = CosimExecution.from_step_size(int(0.05e9))
    slaves = {name: execution.add_local_slave(CosimLocalSlave(fmu_path=str(path), instance_name=name))
              for name, path in fmus.items()}
    refs = {name: {v.name.decode(): v.reference for v in execution.slave_variables(index)}
            for name, index in slaves.items()}
    for source, target in connections:
        (a, y), (b, u) = source.split(".", 1), target.split(".", 1)
        execution.connect_real_variables(slaves[a], refs[a][y], slaves[b], refs[b][u])
    manager = CosimManipulator.create_scenario_manager()
    execution.add_manipulator(manager)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    execution.load_scenario(manager, str(events_file))
    theirs = []
    for _ in range(steps):
        execution.step()
        theirs.append(observer.last_real_values(slaves[probe[0]], [refs[probe[0]][probe[1]]])[0])
    return ours, theirs


#: A HIL bench attempt kept time when no exchange with the robot and no communication point was later than this
#: [s]: the link's round trip is 0.1-1.6 ms and the lateness under 0.1 ms on an idle machine, and a robot
#: program descheduled for 40-90 ms (SIGSTOP, measured) moved the payload 2.5 cm off the simulated run.
KEPT_TIME_S = 0.02


def hil_bench_that_kept_time(bench, attempts: int = 3) -> dict:
    """The results of the first of ``attempts`` calls of ``bench(k)`` whose timing was undisturbed (round trip
    and lateness below KEPT_TIME_S); fails naming every attempt's timing when none was. A real-time bench on a
    shared machine can be disturbed (the robot's process or the master's descheduled); such an attempt measures
    the machine, not the link, so it is reported and repeated rather than compared with the link's bound."""
    import pytest

    seen = []
    for k in range(attempts):
        results = bench(k)
        if results["round_trip_max_s"] < KEPT_TIME_S and results["lateness_max_s"] < KEPT_TIME_S:
            return results
        seen.append(f"round trip max {results['round_trip_max_s'] * 1e3:.1f} ms, lateness max "
                    f"{results['lateness_max_s'] * 1e3:.1f} ms, payload difference "
                    f"{results['payload_difference_max_m'] * 1e3:.1f} mm")
    pytest.fail(f"no HIL bench attempt of {attempts} kept time (< {KEPT_TIME_S * 1e3:g} ms): " + "; ".join(seen))


def catches(pid: int, signum: int) -> bool:
    """Whether process ``pid`` has installed a handler for ``signum`` (its SigCgt mask in /proc)."""
    from pathlib import Path

    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("SigCgt:"):
            return bool(int(line.split()[1], 16) >> (signum - 1) & 1)
    return False


def wait_for_handlers(process, signum: int, timeout: float = 60.0) -> None:
    """Block until ``process`` (a subprocess.Popen) has installed its handler for ``signum``: the entry point's
    first act. A signal sent before it is lost (a test run from a job that ignores SIGINT) or kills the
    interpreter; on a loaded machine the interpreter alone can take seconds to get there."""
    import time

    deadline = time.monotonic() + timeout
    while not catches(process.pid, signum):
        if process.poll() is not None or time.monotonic() > deadline:
            raise AssertionError(f"the program never installed its handler of signal {signum}")
        time.sleep(0.002)
