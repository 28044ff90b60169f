"""The engine's example (examples/spring_chain): built and run with the engine alone, as its README says,
against the chain's own physics: three equal masses joined by two springs of stiffness k, free at both
ends, mass 1 pulled 0.1 m to the left at rest: its modes are the rigid one and omega^2 = k/m, 3 k/m, so
x1(t) = -0.1/3 - 0.05 cos(sqrt(k/m) t) - 0.1/6 cos(sqrt(3k/m) t) around its place, and the momentum stays 0."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from orchestrator.results import read_results

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "spring_chain"
K, M = 10.0, 1.0


@pytest.fixture(scope="module")
def example(tmp_path_factory) -> Path:
    """The example's folder, copied, with its FMUs built by its own build.py."""
    folder = tmp_path_factory.mktemp("spring_chain")
    for name in ("chain.toml", "Mass.py", "Spring.py", "build.py"):
        shutil.copy(EXAMPLE / name, folder / name)
    done = subprocess.run([sys.executable, str(folder / "build.py")], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return folder


def run(example: Path, out: Path, step: float) -> dict[str, np.ndarray]:
    done = subprocess.run([sys.executable, "-m", "orchestrator", "run", str(example / "chain.toml"), "--out", str(out),
                           "--base-step", str(step), "--stop-time", "5", "--quiet"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return read_results(out)


def first_mass_error(d: dict[str, np.ndarray]) -> float:
    t = d["time"]
    exact = -0.1 / 3 - 0.05 * np.cos(np.sqrt(K / M) * t) - 0.1 / 6 * np.cos(np.sqrt(3 * K / M) * t)
    return float(np.abs(d["mass1.x"] - exact).max())


def test_the_example_runs_with_the_engine_alone_and_follows_the_chains_modes(example, tmp_path):
    """Jacobi coupling lags each force by one step, a first-order error: halving the step halves it."""
    coarse, fine = run(example, tmp_path / "coarse", 0.001), run(example, tmp_path / "fine", 0.0005)
    error_coarse, error_fine = first_mass_error(coarse), first_mass_error(fine)
    assert error_coarse < 0.005  # of a 0.1 m swing, over 5 s
    assert 1.6 < error_coarse / error_fine < 2.4
    momentum = M * (fine["mass1.v"] + fine["mass2.v"] + fine["mass3.v"])
    assert np.abs(momentum).max() < 1e-12  # the springs push both ends equally and oppositely
    assert np.abs(fine["spring1.left.force"] + fine["spring1.right.force"]).max() < 1e-12


def test_the_example_names_no_application(example):
    text = "".join((EXAMPLE / name).read_text() for name in ("chain.toml", "Mass.py", "Spring.py", "build.py"))
    assert "balloon" not in text.lower() and "cosim." not in text and "balloon_app" not in text
