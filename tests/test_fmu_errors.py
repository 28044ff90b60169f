"""Bad input never crashes the host: the FMU logs the variable, the value and the reason,
and the FMI status tells the master (under fmpy and under libcosim)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from orchestrator.errors import FmuCallError
from orchestrator.fmu import Fmu

BAD_PARAMETERS = [
    ("BalloonPlant", "balloon.mass", -1.0, "balloon.mass = -1.0: must be a finite number > 0"),
    ("BalloonPlant", "payload.mass", math.nan, "payload.mass = nan: must be a finite number > 0"),
    ("BalloonPlant", "tether.length", 0.0, "tether.length = 0.0: must be a finite number > 0"),
    ("BalloonPlant", "tether.model", "bungee", "tether.model = 'bungee': allowed: rigid, elastic"),
    ("Ugv", "a_max", -0.1, "a_max = -0.1: must be a finite number > 0"),
    ("Ugv", "drive", "tracks", "drive = 'tracks': allowed: kinematic, wheels"),
    ("Ugv", "wheel.motor_time_constant", 0.0, "wheel.motor_time_constant = 0.0: must be a finite number > 0"),
    ("Mpc", "reference.waypoints", "0 0 0; 5 1 1 1", "row 1 = '0 0 0': must be four finite numbers"),
]


def initialise(fmu: Fmu, values: dict):
    instance = fmu.instantiate("component")
    instance.set_values(values)
    instance.setup_experiment(0.0)
    instance.enter_initialization_mode()
    instance.exit_initialization_mode()
    return instance


@pytest.mark.parametrize("name, variable, value, message", BAD_PARAMETERS)
def test_invalid_parameter_fails_initialisation_under_the_orchestrator(built_fmus, name, variable, value, message):
    fmu = Fmu(built_fmus[name])
    with pytest.raises(FmuCallError, match="fmi2ExitInitializationMode") as info:
        initialise(fmu, {variable: value})
    assert message in str(info.value)
    errors = [m for m in info.value.messages if m.status == "error"]
    assert errors and message in errors[0].text
    fmu.cleanup()


LIBCOSIM_RUN = """
import sys
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimSlave import CosimLocalSlave
execution = CosimExecution.from_step_size(int(0.05e9))
index = execution.add_local_slave(CosimLocalSlave(fmu_path=sys.argv[1], instance_name="component"))
refs = {v.name.decode(): v.reference for v in execution.slave_variables(index)}
execution.real_initial_value(index, refs[sys.argv[2]], float(sys.argv[3]))
print("simulate_until:", execution.simulate_until(int(1e9)), execution.status().state, flush=True)
"""


@pytest.mark.parametrize("name, variable, value, message", BAD_PARAMETERS[:1] + BAD_PARAMETERS[4:5])
def test_invalid_parameter_is_reported_by_libcosim_which_then_terminates(built_fmus, name, variable, value, message):
    """A native FMU answers fmi2ExitInitializationMode with fmi2Error, as FMI 2.0 says; libcosim 0.11 (libcosimpy
    0.0.6) logs the FMU's message and then ends the process with std::terminate (a cosim::error thrown on its
    worker thread). This test pins that behaviour: when libcosim handles the error, it fails, and the README's
    known limit can go."""
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-c", LIBCOSIM_RUN, str(built_fmus[name]), variable, str(value)],
                          capture_output=True, text=True, timeout=120, check=False)
    assert message in done.stdout + done.stderr
    assert done.returncode == -6 and "terminate called after throwing an instance of 'cosim::error'" in done.stderr


def test_nan_input_discards_the_step_and_keeps_the_state(built_fmus):
    fmu = Fmu(built_fmus["BalloonPlant"])
    plant = initialise(fmu, {})
    before = plant.get_values(["balloon.z"])
    plant.set_values({"ugv2.x": math.nan})
    with pytest.raises(FmuCallError, match=r"fmi2DoStep returned error: input ugv2.x = nan at t = 0 s: must be a "
                                           r"finite number"):
        plant.do_step(0.0, 0.05)
    plant.set_values({"ugv2.x": -1.75})
    assert plant.get_values(["balloon.z"]) == before  # nothing moved
    plant.do_step(0.0, 0.05)  # and it continues once the input is valid again
    plant.terminate()
    plant.free()
    fmu.cleanup()


def test_nan_input_stops_libcosim_with_the_message(built_fmus, capfd):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimSlave import CosimLocalSlave

    execution = CosimExecution.from_step_size(int(0.05e9))
    index = execution.add_local_slave(CosimLocalSlave(fmu_path=str(built_fmus["Ugv"]), instance_name="ugv"))
    refs = {v.name.decode(): v.reference for v in execution.slave_variables(index)}
    execution.real_initial_value(index, refs["ay"], math.nan)
    assert execution.simulate_until(int(1e9)) is False
    captured = capfd.readouterr()
    assert "input ay = nan" in captured.out + captured.err


def test_diverging_integration_is_discarded_with_the_diverging_state_named(built_fmus):
    fmu = Fmu(built_fmus["BalloonPlant"])
    plant = initialise(fmu, {"integrator.max_substep": 0.05})  # RK4 at 50 ms is unstable for the stiff payload string
    plant.set_values({"ugv1.vx": 0.1})
    with pytest.raises(FmuCallError, match="fmi2DoStep returned error: .* integration diverged .* reduce "
                                           "integrator.max_substep"):
        for k in range(400):
            plant.do_step(k * 0.05, 0.05)
    values = plant.get_values(["balloon.z", "payload.z"])
    assert all(np.isfinite(list(values.values())))  # the last good state is kept
    plant.free()
    fmu.cleanup()


def test_freeing_after_a_failed_initialisation_does_not_crash(built_fmus):
    fmu = Fmu(built_fmus["BalloonPlant"])
    with pytest.raises(FmuCallError):
        initialise(fmu, {"balloon.mass": -1.0})
    healthy = initialise(fmu, {})  # another instance in the same process still works
    healthy.do_step(0.0, 0.05)
    healthy.free()
    fmu.cleanup()


def _equilibrium_payload_height(radius: float) -> float:
    from cosim.equilibrium import EquilibriumSolver
    from cosim.parameters import PlantParams
    from cosim.plant import PlantModel
    from cosim.simulate import ring_positions

    return EquilibriumSolver(PlantModel(PlantParams())).solve(ring_positions(radius)).x[8]


def _ring_inputs(radius: float) -> dict:
    from cosim.simulate import ring_positions

    ring = ring_positions(radius)
    return {f"ugv{i + 1}.{a}": ring[i, k] for i in range(3) for k, a in enumerate("xy")}


def test_plant_starts_at_the_equilibrium_of_inputs_set_during_initialisation(built_fmus):
    fmu = Fmu(built_fmus["BalloonPlant"])
    plant = fmu.instantiate("plant")
    plant.setup_experiment(0.0)
    plant.enter_initialization_mode()
    plant.set_values(_ring_inputs(3.7))
    plant.exit_initialization_mode()
    assert plant.get_values(["payload.z"])["payload.z"] == pytest.approx(_equilibrium_payload_height(3.7), abs=1e-9)
    plant.do_step(0.0, 0.05)
    assert abs(plant.get_values(["balloon.vz"])["balloon.vz"]) < 1e-9  # at rest: nothing moves
    plant.free()
    fmu.cleanup()


def test_plant_restarts_at_the_equilibrium_of_inputs_first_seen_at_the_first_step(built_fmus):
    fmu = Fmu(built_fmus["BalloonPlant"])
    plant = initialise(fmu, {})  # initialised with the default inputs (3.5 m ring)
    plant.set_values(_ring_inputs(3.8))
    plant.do_step(0.0, 0.05)
    assert plant.get_values(["payload.z"])["payload.z"] == pytest.approx(_equilibrium_payload_height(3.8), abs=1e-9)
    plant.free()
    fmu.cleanup()
