"""A state saved mid-run and restored reproduces the continuation exactly (the whole internal state)."""

from __future__ import annotations

import pytest

from orchestrator.fmu import Fmu

from .test_fmu_interop import CASES, DT, MPC_CASE


def run_steps(instance, inputs, first: int, last: int, outputs: list[str], dt: float = DT) -> list[list[float]]:
    rows = []
    for k in range(first, last):
        instance.set_values(inputs(k * dt))
        instance.do_step(k * dt, dt)
        rows.append(list(instance.get_values(outputs).values()))
    return rows


def started(fmu: Fmu, name: str, start_values: dict):
    instance = fmu.instantiate(name)
    instance.set_values(start_values)
    instance.setup_experiment(0.0)
    instance.enter_initialization_mode()
    instance.exit_initialization_mode()
    return instance


CASES_WITH_MPC = {**{name: (name, *case, DT, 10, 30) for name, case in CASES.items()},
                  "Mpc-ltv": ("Mpc", *MPC_CASE, 1.0, 2, 6)}


@pytest.mark.parametrize("case", sorted(CASES_WITH_MPC))
def test_restored_state_reproduces_the_continuation_exactly(built_fmus, case):
    name, start_values, outputs, inputs, dt, saved_at, end = CASES_WITH_MPC[case]
    fmu = Fmu(built_fmus[name])
    try:
        a = started(fmu, "a", start_values)
        run_steps(a, inputs, 0, saved_at, outputs, dt)
        state = a.get_state()
        first = run_steps(a, inputs, saved_at, end, outputs, dt)
        a.set_state(state)
        again = run_steps(a, inputs, saved_at, end, outputs, dt)
        assert again == first  # bit for bit

        # The serialized state moved into a fresh instance continues identically too.
        data = a.serialize_state(state)
        a.free_state(state)  # a copied state is the host's to free (fmi2FreeFMUstate)
        b = started(fmu, "b", start_values)
        b.set_state(b.deserialize_state(data))
        moved = run_steps(b, inputs, saved_at, end, outputs, dt)
        assert moved == first
        assert first[0] != first[-1]  # the continuation is not trivial
        for instance in (a, b):
            instance.terminate()
            instance.free()
    finally:
        fmu.cleanup()
