"""Helpers shared by the benchmark scripts (they print numbers; nothing here asserts timing)."""

from __future__ import annotations

import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
BUILD = REPO / "build"


def ensure_built() -> Path:
    """Build the FMUs and scenario archives if they are missing; returns the build folder."""
    if not (BUILD / "scenarios" / "paper_closed_loop.ssp").exists():
        subprocess.run([sys.executable, "-m", "balloon_app", "build"], check=True, cwd=REPO)
    return BUILD


def timed(function, repeat: int = 5) -> list[float]:
    """Wall times [s] of ``repeat`` calls."""
    times = []
    for _ in range(repeat):
        started = time.perf_counter()
        function()
        times.append(time.perf_counter() - started)
    return times


def median(values) -> float:
    return statistics.median(values)


def quiet_libcosim() -> None:
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.WARNING)
