"""A state saved mid-run and restored reproduces the continuation exactly (the whole internal state)."""

from __future__ import annotations

import pytest

from orchestrator.fmu import Fmu

from .test_fmu_interop import CASES, DT


def run_steps(instance, inputs, first: int, last: int, outputs: list[str]) -> list[list[float]]:
    rows = []
    for k in range(first, last):
        instance.set_values(inputs(k * DT))
        instance.do_step(k * DT, DT)
        rows.append(list(instance.get_values(outputs).values()))
    return rows


def started(fmu: Fmu, name: str, start_values: dict):
    instance = fmu.instantiate(name)
    instance.set_values(start_values)
    instance.setup_experiment(0.0)
    instance.enter_initialization_mode()
    instance.exit_initialization_mode()
    return instance


@pytest.mark.parametrize("name", sorted(CASES))
def test_restored_state_reproduces_the_continuation_exactly(built_fmus, name):
    start_values, outputs, inputs = CASES[name]
    fmu = Fmu(built_fmus[name])
    try:
        a = started(fmu, "a", start_values)
        run_steps(a, inputs, 0, 10, outputs)
        state = a.get_state()
        first = run_steps(a, inputs, 10, 30, outputs)
        a.set_state(state)
        again = run_steps(a, inputs, 10, 30, outputs)
        assert again == first  # bit for bit

        # The serialized state moved into a fresh instance continues identically too.
        data = a.serialize_state(state)
        b = started(fmu, "b", start_values)
        b.set_state(b.deserialize_state(data))
        moved = run_steps(b, inputs, 10, 30, outputs)
        assert moved == first
        assert first[0] != first[-1]  # the continuation is not trivial
        for instance in (a, b):
            instance.terminate()
            instance.free()
    finally:
        fmu.cleanup()
