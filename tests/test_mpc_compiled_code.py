"""The MPC's model code, generated once with the physical parameters an input (cosim.mpc.parametric): Mpc.fmu
carries it compiled, so a run compiles nothing; the Python controller (tests, benches) compiles it once into its
cache, and no parameter value makes it compile again.

Independent expectations: the parametric functions with p bound to a plant's values must equal the model built
from that plant's numbers (the equations folded with constants, cosim.mpc.prediction), on a plant far from the
defaults (Mars); the FMU's run with an empty compile cache must leave the cache untouched.
"""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from cosim.mpc.numerics import MPC_NUMERICS
from cosim.mpc.controller import MpcController, MpcSettings
from cosim.mpc.parametric import parameter_vector, symbolic_params
from cosim.mpc.prediction import PredictionModel
from cosim.parameters import PlantParams, TetherParams, UgvParams, mars_plant

from .support import build_folder

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.parametrize("plant", [PlantParams(tethers=TetherParams(model="rigid")), mars_plant()],
                         ids=["earth", "mars"])
def test_the_parametric_model_with_a_plants_values_is_the_model_of_its_numbers(plant):
    numeric = PredictionModel(plant, UgvParams(), 1.0, 5)
    symbols, p = symbolic_params(plant)
    parametric = PredictionModel(symbols, UgvParams(), 1.0, 5, p)
    values = parameter_vector(plant)
    assert values.shape == (p.numel(),) and np.all(np.isfinite(values))
    rng = np.random.default_rng(7)
    x = 0.05 * rng.standard_normal(numeric.n_x)
    x[2] += 4.0  # the balloon above its robots
    u, wind, d = np.abs(rng.standard_normal(numeric.n_u)), np.array([0.3, -0.2, 0.0]), 0.01 * rng.standard_normal(9)
    for ours, theirs in zip(parametric.linearised_disturbed(x, u, wind, d, values), numeric.linearised_disturbed(x, u, wind, d)):
        np.testing.assert_allclose(np.asarray(ours), np.asarray(theirs), rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(np.asarray(parametric.shoot_disturbed(x, u, wind, d, 0.7, values)),
                               np.asarray(numeric.shoot_disturbed(x, u, wind, d, 0.7)), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(np.asarray(parametric.output(x, values)), np.asarray(numeric.output(x)), atol=1e-12)


def test_one_compiled_library_serves_every_parameter_value(tmp_path, monkeypatch):
    """The compile cache's key no longer holds the parameter values: a second plant (heavier balloon, longer
    tethers) reuses the first one's libraries, building nothing."""
    monkeypatch.setenv("COSIM_JIT_CACHE", str(tmp_path))
    first = MpcController(PlantParams(tethers=TetherParams(model="rigid")), UgvParams(), MpcSettings())
    heavier = replace(PlantParams(), balloon=replace(PlantParams().balloon, mass=3.8),
                      tethers=TetherParams(model="rigid", length=4.5))
    second = MpcController(heavier, UgvParams(), MpcSettings())
    assert [r.library for r in second.compile_reports] == [r.library for r in first.compile_reports]
    assert all(r.library is not None for r in second.compile_reports) and not any(r.built for r in second.compile_reports)
    model_code = sorted(p.name for p in tmp_path.iterdir() if p.name != MPC_NUMERICS.file_name())  # (parameter-free)
    assert model_code == sorted(r.library.name for r in first.compile_reports)


def test_another_number_of_substeps_compiles_nothing(built_fmus, tmp_path):
    """mpc.substeps = 4 (the default is 5): Mpc.fmu's shooting code is one RK4 step, of which the C takes
    ``substeps`` per interval, so nothing is compiled (the compile cache is never made), and the run tracks."""
    done, cache = run_with_cache(built_fmus, tmp_path, tmp_path / "cache", "--stop-time", "2", "--set", "mpc.mpc.substeps=4")
    assert done.returncode in (0, 3), done.stderr
    assert not cache.exists() and "compiled on first use" not in done.stderr


def run_with_cache(fmus: dict, folder: Path, cache: Path, *options: str) -> tuple[subprocess.CompletedProcess, Path]:
    """`cosim run paper_closed_loop` on ``fmus`` with the compile cache at ``cache``."""
    env = {**os.environ, "COSIM_JIT_CACHE": str(cache), "COSIM_BUILD_DIR": str(build_folder(fmus, folder))}
    done = subprocess.run([sys.executable, "-m", "balloon_app", "run", str(ROOT / "balloon_app" / "scenarios" /
                           "paper_closed_loop.toml"), "--out", str(folder / "run"), *options], capture_output=True,
                          text=True, env=env, timeout=900)
    return done, cache


def test_code_that_cannot_be_compiled_runs_in_the_interpreter_and_the_notes_say_why(tmp_path, monkeypatch):
    """A compile cache that cannot be made (under a file) and no build's libraries for the model code: the model
    functions run in CasADi's interpreter, the controller still solves, and its notes say so with the reason (it
    fell back without a word once)."""
    from cosim.mpc.codegen import compile_notes

    numerics, reason = MPC_NUMERICS.compile_into(tmp_path / "prebuilt")  # the MPC's own C, as an FMU carries it
    assert not reason, reason
    blocked = tmp_path / "a-file"
    blocked.write_text("")
    monkeypatch.setenv("COSIM_JIT_CACHE", str(blocked / "cache"))
    controller = MpcController(PlantParams(), UgvParams(), MpcSettings(), (numerics.parent,))
    notes = compile_notes(controller.compile_reports)
    assert len(notes) == 2 and all("runs in CasADi's interpreter (slower)" in n for n in notes), notes
    state = np.zeros(controller.model.layout.size)
    assert np.all(np.isfinite(controller.solve(state, np.zeros((15, 3))).accelerations))
