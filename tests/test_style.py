"""The project's rule set (pyproject.toml [tool.ruff]): pycodestyle, pyflakes, and a docstring on every public
class, method and function of the library, the engine, the application and the FMU definitions."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def test_ruff_finds_nothing():
    checked = subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache", str(REPO)], capture_output=True,
                             text=True, cwd=REPO)
    assert checked.returncode == 0, checked.stdout + checked.stderr
