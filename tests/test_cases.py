"""The paper's feed-forward validation experiments (scenarios/case1..3.toml) with Profile.fmu.

Expectations come from the static equilibrium at the UGVs' final positions (cosim.equilibrium,
not the co-simulation): Cases 1 and 2 translate the payload by the UGVs' displacement along X
and Y, Case 3 lowers it. The slow sway mode is lightly damped, so the payload's position is
averaged over the last 15 s, and compared within 0.1 m (translation) and 0.02 m (height).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cosim.equilibrium import EquilibriumSolver
from cosim.parameters import PlantParams
from cosim.plant import PlantModel

SCENARIOS = Path(__file__).resolve().parent.parent / "balloon_app" / "scenarios"


def _run_case(case: int, built_fmus, tmp_path, overrides=None) -> dict:
    from balloon_app.build import pack_source
    from orchestrator.results import read_results
    from orchestrator.run import RunOptions, run

    archive = pack_source(SCENARIOS / f"case{case}.toml", built_fmus["BalloonPlant"].parent, tmp_path / f"case{case}.ssp")
    result = run(archive, RunOptions(out=tmp_path / f"case{case}", overrides=overrides or {}))
    assert result.status == "completed", result.error
    return read_results(tmp_path / f"case{case}")


def _equilibrium_payload(d: dict) -> np.ndarray:
    final = np.array([[d[f"ugv{i}.x"][-1], d[f"ugv{i}.y"][-1]] for i in (1, 2, 3)])
    eq = EquilibriumSolver(PlantModel(PlantParams())).solve(final)
    return np.array([eq.outputs[f"payload.{a}"] for a in "xyz"])


def _late_mean(d: dict) -> np.ndarray:
    late = d["time"] >= d["time"][-1] - 15.0
    return np.array([d[f"plant.payload.{a}"][late].mean() for a in "xyz"])


@pytest.mark.parametrize("case, axis", [(1, 0), (2, 1)])
def test_cases_1_and_2_translate_the_payload_along_x_and_y(case, axis, built_fmus, tmp_path):
    d = _run_case(case, built_fmus, tmp_path)
    moved = np.array([d[f"ugv1.{a}"][-1] - d[f"ugv1.{a}"][0] for a in "xy"])
    assert moved[axis] == pytest.approx(0.05 * 3.0 * (3.0 + 2.0), rel=1e-9)  # a t_accel (t_accel + t_coast)
    assert moved[1 - axis] == pytest.approx(0.0, abs=1e-12)
    start = np.array([d[f"plant.payload.{a}"][0] for a in "xyz"])
    expected = _equilibrium_payload(d)
    assert expected[axis] - start[axis] == pytest.approx(moved[axis], abs=1e-6)  # translation invariance
    assert _late_mean(d)[axis] == pytest.approx(expected[axis], abs=0.1)
    assert abs(_late_mean(d)[1 - axis]) < 0.05 and _late_mean(d)[2] == pytest.approx(start[2], abs=0.02)


def test_case_3_lowers_the_payload(built_fmus, tmp_path):
    d = _run_case(3, built_fmus, tmp_path)
    assert d["ugv1.x"][-1] - d["ugv1.x"][0] == pytest.approx(0.45, rel=1e-9)
    assert d["ugv2.x"][-1] - d["ugv2.x"][0] == pytest.approx(-0.45, rel=1e-9)
    start_z, expected = d["plant.payload.z"][0], _equilibrium_payload(d)
    assert expected[2] < start_z - 0.2  # apart means down
    assert _late_mean(d)[2] == pytest.approx(expected[2], abs=0.02)
    assert d["plant.ground.normal_force"].max() == 0.0  # lowered, not landed


def test_a_velocity_table_replays_the_moves_exactly(built_fmus, tmp_path):
    """Case 1's move as a velocity table (linear between the breakpoints): the same UGV motion."""
    moves = _run_case(1, built_fmus, tmp_path / "moves")
    rows = "; ".join(f"{t} " + " ".join(f"{v} 0" for _ in range(3)) for t, v in ((0, 0), (2, 0), (5, 0.15), (7, 0.15), (10, 0)))
    table = _run_case(1, built_fmus, tmp_path / "table", {"profile.mode": "table", "profile.table": rows,
                                                          "profile.table.quantity": "velocity"})
    for name in ("ugv1.x", "ugv2.vx", "plant.payload.x"):
        assert np.abs(table[name] - moves[name]).max() < 1e-9
