"""The package as a user installs it: a wheel (python -m build) in a fresh virtual environment, used from an
empty folder with no checkout in sight."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from orchestrator.results import read_results

REPO = Path(__file__).resolve().parent.parent


def sh(*args, cwd: Path, env: dict | None = None, timeout: float = 900) -> subprocess.CompletedProcess:
    done = subprocess.run([str(a) for a in args], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert done.returncode == 0, f"{args}:\n{done.stdout[-2000:]}\n{done.stderr[-3000:]}"
    return done


def test_the_wheel_builds_its_fmus_and_runs_the_paper_scenario_by_name(tmp_path):
    sh(sys.executable, "-m", "build", "--wheel", "--outdir", tmp_path / "dist", REPO, cwd=tmp_path)
    (wheel,) = (tmp_path / "dist").glob("balloon_cosim-*.whl")
    sh(sys.executable, "-m", "venv", tmp_path / "venv", cwd=tmp_path)
    python = tmp_path / "venv" / "bin" / "python"
    sh(python, "-m", "pip", "install", "--quiet", wheel, cwd=tmp_path)
    empty = tmp_path / "empty"
    empty.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV", "COSIM_BUILD_DIR")}
    env.update(XDG_DATA_HOME=str(tmp_path / "data"), PATH=f"{tmp_path / 'venv' / 'bin'}:{env['PATH']}")
    cosim = tmp_path / "venv" / "bin" / "cosim"
    built = sh(cosim, "build", cwd=empty, env=env).stdout
    user_build = tmp_path / "data" / "balloon-cosim" / "build"
    assert str(user_build / "scenarios" / "paper_closed_loop.ssp") in built
    listed = sh(cosim, "scenarios", cwd=empty, env=env).stdout
    assert all(f"{name}" in listed for name in ("paper_closed_loop", "paper_wind", "mars_tracking", "case1"))
    assert "not built" not in listed
    sh(cosim, "run", "paper_closed_loop", "--out", "out", "--quiet", cwd=empty, env=env)
    d = read_results(empty / "out")
    final = np.array([d[f"plant.payload.{a}"][-1] for a in "xyz"])
    assert np.linalg.norm(final - [1.0, -1.0, 0.1]) < 0.03  # the paper's last waypoint, within its 3 cm
    assert sorted(p.name for p in empty.iterdir()) == ["out"]  # nothing else written into the working folder
