"""Shared fixtures: models are built once per test session (building takes ~0.2 s).

The session's temporary files (pytest's own tmp_path folders, the FMU builds,
what fmpy, libcosim and Dask unpack or spill, and every subprocess's) go to one
folder of this run, $TMPDIR set at import; it is removed when the tests pass
and kept, with its path printed, when they fail.
"""

from __future__ import annotations

import os as _os
import tempfile as _tempfile

SESSION_TMP = _tempfile.mkdtemp(prefix="balloon-cosim-tests-")
_os.environ["TMPDIR"] = SESSION_TMP
_tempfile.tempdir = SESSION_TMP

import numpy as np
import pytest

from cosim.equilibrium import EquilibriumSolver
from cosim.parameters import PlantParams, TetherParams
from cosim.plant import PlantModel
from cosim.simulate import ring_positions

from .support import HANGING_RADIUS


@pytest.fixture(scope="session")
def elastic_params() -> PlantParams:
    return PlantParams()


@pytest.fixture(scope="session")
def rigid_params() -> PlantParams:
    return PlantParams(tethers=TetherParams(model="rigid"))


@pytest.fixture(scope="session")
def elastic_model(elastic_params) -> PlantModel:
    return PlantModel(elastic_params)


@pytest.fixture(scope="session")
def rigid_model(rigid_params) -> PlantModel:
    return PlantModel(rigid_params)


@pytest.fixture(scope="session")
def hanging_ring() -> np.ndarray:
    return ring_positions(HANGING_RADIUS)


@pytest.fixture(scope="session")
def elastic_solver(elastic_model) -> EquilibriumSolver:
    return EquilibriumSolver(elastic_model)


@pytest.fixture(scope="session")
def rigid_solver(rigid_model) -> EquilibriumSolver:
    return EquilibriumSolver(rigid_model)


@pytest.fixture(scope="session")
def built_fmus(tmp_path_factory) -> dict:
    """Every FMU, built once per test session into a temporary folder, in a subprocess like `cosim build`:
    {name: path}."""
    import subprocess
    import sys
    from pathlib import Path

    out = tmp_path_factory.mktemp("fmus")
    completed = subprocess.run([sys.executable, "-m", "fmus.build", "--out", str(out)], capture_output=True, text=True)
    assert completed.returncode == 0, completed.stderr
    return {Path(p).stem: Path(p) for p in completed.stdout.split()}


@pytest.fixture(scope="session")
def fmus_for_robots(built_fmus):
    """build(n) -> {name: path}: the session's FMUs with BalloonPlant, Mpc and Profile for n robots, built on
    first request into the session folder's variant subfolder (fmus.variants.variant_folder), as `cosim build
    --robots N` does."""
    import subprocess
    import sys
    from pathlib import Path

    from cosim.parameters import N_UGV
    from fmus.variants import PER_ROBOT_COUNT, variant_folder

    folder, built = next(iter(built_fmus.values())).parent, {N_UGV: built_fmus}

    def build(robots: int) -> dict:
        if robots not in built:
            completed = subprocess.run([sys.executable, "-m", "fmus.build", "--out", str(variant_folder(folder, robots)),
                                        "--robots", str(robots), *PER_ROBOT_COUNT], capture_output=True, text=True)
            assert completed.returncode == 0, completed.stderr
            built[robots] = {**built_fmus, **{Path(p).stem: Path(p) for p in completed.stdout.split()}}
        return built[robots]

    return build


@pytest.fixture(scope="session")
def paper_ssp(built_fmus, tmp_path_factory):
    """The paper's closed-loop scenario packed as an .ssp with the session's FMUs."""
    from pathlib import Path

    from balloon_app.build import pack_source

    source = Path(__file__).resolve().parent.parent / "balloon_app" / "scenarios" / "paper_closed_loop.toml"
    out = tmp_path_factory.mktemp("ssp") / "paper_closed_loop.ssp"
    return pack_source(source, built_fmus["BalloonPlant"].parent, out)


@pytest.fixture(scope="session", autouse=True)
def quiet_libcosim():
    """libcosim logs at debug level by default; keep warnings and errors only."""
    try:
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    except ImportError:
        return
    log_output_level(CosimLogLevel.WARNING)


_exit_status: int | None = None


def pytest_sessionfinish(session, exitstatus):
    global _exit_status
    _exit_status = int(exitstatus)


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config):
    """End the test process without the C exit handlers.

    pythonfmu 0.7 binaries loaded by fmpy.simulate_fmu or by libcosim (not through
    orchestrator.fmu, which works around it) can abort the process while it exits
    (a use-after-free in their library destructor; see
    orchestrator.fmu.release_pythonfmu_state). The exit status is kept.
    """
    import os
    import sys

    import shutil

    if _exit_status == 0:
        shutil.rmtree(SESSION_TMP, ignore_errors=True)
    else:
        print(f"temporary files of this test run: {SESSION_TMP}", file=sys.stderr)
    if _exit_status is not None:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(_exit_status)


@pytest.fixture(scope="session")
def mock_fmus(tmp_path_factory) -> dict:
    """Small pythonfmu FMUs for testing the master (tests/mock_fmus/*.py): {name: path}."""
    from .support import build_scripts

    from pathlib import Path

    out = tmp_path_factory.mktemp("mock_fmus")
    return build_scripts(sorted((Path(__file__).parent / "mock_fmus").glob("*.py")), out)
