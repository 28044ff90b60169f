"""Each FMU under fmpy (simulate_fmu) and under libcosim gives the same outputs."""

from __future__ import annotations

import numpy as np
import pytest
from fmpy import simulate_fmu

from cosim.simulate import ring_positions

from .support import run_libcosim

DT, T_END = 0.05, 3.0
RING = ring_positions(3.5)


def moving_formation(t: float) -> dict[str, float]:
    """All UGVs translating at 0.05 m/s along +x (a consistent input history)."""
    values = {}
    for i in range(3):
        values[f"ugv{i + 1}.x"] = RING[i, 0] + 0.05 * t
        values[f"ugv{i + 1}.vx"] = 0.05
    return values


def step_ramp(t: float) -> dict[str, float]:
    return {"ax": 0.08 if t < 1.0 else -0.03, "alpha": 0.1}


CASES = {
    "BalloonPlant": (
        {"tether.model": "elastic"},
        ["payload.x", "payload.z", "balloon.x", "balloon.theta", "tether1.tension", "payload.dtheta"],
        moving_formation,
    ),
    "Ugv": ({"x0": 1.0, "y0": -2.0, "theta0": 0.3}, ["x", "y", "theta", "vx", "wheel_fl", "wheel_rr"], step_ramp),
    "Mpc": ({"controller.kind": "baseline"}, ["ugv1.ax", "ugv2.ay", "ref.x", "ref.z"],
            lambda t: {"payload.x": 0.1 * t, "ugv1.x": 3.5, "ugv2.y": 3.0}),
}


def measured_rest_state(t: float) -> dict[str, float]:
    """Mpc.fmu inputs of the plant at rest on the 3.5 m ring (from the plant model's equilibrium)."""
    from cosim.equilibrium import EquilibriumSolver
    from cosim.parameters import PlantParams
    from cosim.plant import PlantModel

    if not hasattr(measured_rest_state, "values"):
        eq = EquilibriumSolver(PlantModel(PlantParams())).solve(RING)
        names = ["balloon.x", "balloon.y", "balloon.z", "balloon.phi", "balloon.theta", "balloon.psi",
                 "payload.x", "payload.y", "payload.z", "payload.phi", "payload.theta"]
        values = {n: eq.outputs[n] for n in names}
        for i in range(3):
            values[f"ugv{i + 1}.x"], values[f"ugv{i + 1}.y"] = RING[i]
        measured_rest_state.values = values
    return measured_rest_state.values


MPC_CASE = ({"controller.kind": "ltv"}, ["ugv1.ax", "ugv2.ay", "ugv3.ax", "ref.z"], measured_rest_state)


def fmpy_run(path, start_values, outputs, inputs):
    times = np.round(np.arange(0.0, T_END + DT / 2, DT), 12)
    names = list(inputs(0.0))
    table = np.array([tuple([t] + [inputs(t)[n] for n in names]) for t in times],
                     dtype=[("time", float)] + [(n, float) for n in names])
    result = simulate_fmu(
        str(path), stop_time=T_END, step_size=DT, output_interval=DT, start_values=start_values, input=table, output=outputs
    )
    return np.column_stack([result[n] for n in outputs])[1:]


@pytest.mark.parametrize("name", sorted(CASES))
def test_fmpy_and_libcosim_agree(built_fmus, name):
    start_values, outputs, inputs = CASES[name]
    fmpy_result = fmpy_run(built_fmus[name], start_values, outputs, inputs)
    libcosim_result = run_libcosim(built_fmus[name], name.lower(), start_values, outputs, T_END, DT, inputs)
    assert fmpy_result.shape == libcosim_result.shape == (int(T_END / DT), len(outputs))
    assert np.ptp(fmpy_result, axis=0).max() > 1e-3  # something moved
    scale = np.maximum(np.abs(fmpy_result).max(axis=0), 1e-12)
    assert (np.abs(fmpy_result - libcosim_result).max(axis=0) / scale).max() < 1e-9


def test_plant_and_three_ugvs_run_connected_in_libcosim(built_fmus):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    execution = CosimExecution.from_step_size(int(DT * 1e9))
    plant = execution.add_local_slave(CosimLocalSlave(fmu_path=str(built_fmus["BalloonPlant"]), instance_name="plant"))
    refs = {plant: {v.name.decode(): v.reference for v in execution.slave_variables(plant)}}
    ugvs = []
    for i in range(3):
        index = execution.add_local_slave(CosimLocalSlave(fmu_path=str(built_fmus["Ugv"]), instance_name=f"ugv{i + 1}"))
        refs[index] = {v.name.decode(): v.reference for v in execution.slave_variables(index)}
        execution.real_initial_value(index, refs[index]["x0"], RING[i, 0])
        execution.real_initial_value(index, refs[index]["y0"], RING[i, 1])
        execution.real_initial_value(index, refs[index]["ax"], 0.05)  # all along +x: the paper's Case 1
        for out, inp in (("x", "x"), ("y", "y"), ("vx", "vx"), ("vy", "vy"), ("applied_ax", "ax"), ("applied_ay", "ay")):
            execution.connect_real_variables(index, refs[index][out], plant, refs[plant][f"ugv{i + 1}.{inp}"])
        ugvs.append(index)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    assert execution.simulate_until(int(4.0 * 1e9))
    payload_x, tension = observer.last_real_values(plant, [refs[plant]["payload.x"], refs[plant]["tether1.tension"]])
    ugv_x = observer.last_real_values(ugvs[0], [refs[ugvs[0]]["x"]])[0]
    assert ugv_x == pytest.approx(RING[0, 0] + 0.5 * 0.05 * 4.0**2, rel=1e-12)
    assert payload_x > 0.05  # the payload follows the formation
    assert tension > 1.0
