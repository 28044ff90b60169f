"""``cosim hil-bench``: the paper's scenario with ugv2 on the robot emulator, everything else simulated.

Starts ``cosim robot-emulator`` on a pseudo-terminal in its own process, runs the
scenario in real time with ``--hil ugv2=<pty>``, runs it again all simulated,
and reports the loop lateness and the payload trajectory difference.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np

from .errors import OrchestratorError
from .plotting import read_results
from .run import RunOptions, run


def start_emulator(duration: float, extra: list[str] = ()) -> tuple[subprocess.Popen, str]:
    process = subprocess.Popen([sys.executable, "-m", "cosim.emulator", "--duration", str(duration), *extra],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    port = process.stdout.readline().strip()
    if not port:
        process.kill()
        raise OrchestratorError(f"the robot emulator did not start: {process.stderr.read().strip()}")
    return process, port


def hil_bench(scenario: Path, out: Path, stop_time: float, robot: str = "ugv2", rate: float = 20.0) -> dict:
    """Run both variants at ``rate`` [Hz] communication points; returns the numbers that are printed."""
    if not (rate > 0):
        raise OrchestratorError(f"--rate {rate!r}: must be > 0 Hz")
    step = 1.0 / rate
    common = dict(stop_time=stop_time, base_step=step, overrides={"plant.solver.expected_step": step})
    emulator, port = start_emulator(stop_time + 10.0)
    try:
        hil = run(scenario, RunOptions(out=out / "hil", hil={robot: port}, **common))
    finally:
        emulator.terminate()
        emulator.wait(timeout=10)
    simulated = run(scenario, RunOptions(out=out / "simulated", **common))
    if hil.status != "completed" or simulated.status != "completed":
        raise OrchestratorError(f"hil run {hil.status} ({hil.error}), simulated run {simulated.status} ({simulated.error})")
    a, b = read_results(out / "hil"), read_results(out / "simulated")
    n = min(len(a["time"]), len(b["time"]))
    difference = np.sqrt(sum((a[f"plant.payload.{x}"][:n] - b[f"plant.payload.{x}"][:n]) ** 2 for x in "xyz"))
    return {"port": port, **hil.metadata["real_time"], "payload_difference_max_m": float(difference.max()),
            "payload_difference_rms_m": float(np.sqrt(np.mean(difference**2)))}
