"""The "bring your own controller" example (examples/own_controller): a pythonfmu FMU of a user's own in
Mpc.fmu's place, built by its build.py and run as its README says.

Independent expectation: its law is the PD baseline, so its closed loop must be Mpc.fmu's with
controller.kind = baseline (the same law behind another FMU, another sampling clock and another variable
table): any difference is a wiring, timing or naming fault of the drop-in. And the paper's task judges it like
the MPC: the PD misses it (about 3.0 m in the settled window), so the run ends degraded, exit code 3.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from orchestrator.results import read_results

from .support import build_folder

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "examples" / "own_controller"
PAPER = ROOT / "balloon_app" / "scenarios" / "paper_closed_loop.toml"
COMPARED = [f"plant.payload.{a}" for a in "xyz"] + [f"ugv{i}.{f}" for i in (1, 2, 3) for f in ("x", "y")] + \
    [f"mpc.ugv{i}.{f}" for i in (1, 2, 3) for f in ("ax", "ay")] + ["mpc.ref.x", "mpc.ref.y", "mpc.ref.z", "mpc.status"]


@pytest.fixture(scope="module")
def example(tmp_path_factory) -> Path:
    """The example's folder, copied, with its FMU built by its own build.py."""
    folder = tmp_path_factory.mktemp("own_controller")
    for name in ("PdController.py", "build.py", "paper_pd.toml"):
        shutil.copy(EXAMPLE / name, folder / name)
    done = subprocess.run([sys.executable, str(folder / "build.py")], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert (folder / "fmus" / "PdController.fmu").is_file()
    return folder


def cosim_run(source, out: Path, build: Path, *options: str) -> subprocess.CompletedProcess:
    """`cosim run SOURCE --out OUT OPTIONS` with the session's FMUs as the build folder."""
    env = {**os.environ, "COSIM_BUILD_DIR": str(build)}
    return subprocess.run([sys.executable, "-m", "balloon_app", "run", str(source), "--out", str(out), *options],
                          capture_output=True, text=True, env=env, timeout=600)


def test_own_controller_flies_the_closed_loop_of_the_same_law_in_mpc_fmu(example, built_fmus, tmp_path):
    build = build_folder(built_fmus, tmp_path)
    own = cosim_run(example / "paper_pd.toml", tmp_path / "own", build)
    same_law = cosim_run(PAPER, tmp_path / "mpc", build, "--set", "mpc.controller.kind=baseline")
    for done in (own, same_law):
        assert done.returncode == 3, done.stderr  # degraded: the PD law misses the paper's task
        assert "Traceback" not in done.stderr
    assert "from its reference" in own.stderr and "task.tolerance 0.03 m" in own.stderr
    mine, theirs = read_results(tmp_path / "own"), read_results(tmp_path / "mpc")
    np.testing.assert_array_equal(mine["time"], theirs["time"])
    for name in COMPARED:
        difference = float(np.abs(mine[name] - theirs[name]).max())
        assert difference <= 1e-9, f"{name} differs by {difference:.3g} from Mpc.fmu's baseline"
    settled = mine["time"] >= 30.0
    error = np.sqrt(sum((mine[f"plant.payload.{a}"] - mine[f"mpc.ref.{a}"]) ** 2 for a in "xyz"))[settled]
    assert error.max() > 1.0  # the documented miss (3.0 m): the verdict has something real to report


@pytest.mark.parametrize("setting, named", [("mpc.kp=-1", "kp"), ("mpc.reference.waypoints=0 1 2", "reference.waypoints"),
                                            ("mpc.sample_time=0", "sample_time")])
def test_own_controller_refuses_a_bad_parameter_before_time_zero(example, built_fmus, tmp_path, setting, named):
    done = cosim_run(example / "paper_pd.toml", tmp_path / "run", build_folder(built_fmus, tmp_path), "--set", setting)
    assert done.returncode == 2, done.stderr
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in done.stderr, done.stderr
    assert "before time 0" in lines[0] and named in lines[0]


def test_the_example_documents_the_commands_it_is_run_with():
    readme = (EXAMPLE / "README.md").read_text()
    assert "examples/own_controller/build.py" in readme and "cosim run examples/own_controller/paper_pd.toml" in readme
    assert "class PdController(Fmi2Slave):" in (EXAMPLE / "PdController.py").read_text()
