"""``cosim hil-bench``: the paper's scenario with ugv2 on a robot program, everything else simulated.

Starts the robot program in its own process (``--robot emulator``: the Python
robot emulator on a pseudo-terminal; ``--robot firmware``: the C firmware's
host simulation, on a pseudo-terminal or, ``--link tcp``, a TCP port of
127.0.0.1), runs the scenario in real time with ``--hil ugv2=<port>``, runs it
again all simulated, and reports the loop lateness, the link's round trip and
the payload trajectory difference.
"""

from __future__ import annotations

import math
import subprocess
from pathlib import Path

import numpy as np

from orchestrator.application import ModelLibrary
from orchestrator.errors import OrchestratorError, ScenarioError
from orchestrator.interrupts import InterruptFlag
from orchestrator.outputs import claimed_folder
from orchestrator.results import read_results
from orchestrator.recording import recorded_command
from orchestrator.run import RunOptions, run

from .firmware import start_robot, stop_robot
from .library import model_library


def start_emulator(duration: float, extra: list[str] = ()) -> tuple[subprocess.Popen, str]:
    """Start ``cosim robot-emulator`` on a pty for ``duration`` [s]; returns the process and the pty."""
    return start_robot("emulator", "pty", duration, list(extra))


#: The controller's timing in both halves of the bench (hil_bench's docstring).
BENCH_TIMING = {"mpc.timing.compute_time": "instant"}
#: What `cosim hil-bench` writes into its folder.
BENCH_FILES = ("hil", "simulated", "metadata.json")


def hil_bench(scenario: Path, out: Path, stop_time: float, robot: str = "ugv2", rate: float = 20.0,
              overwrite: bool = False, interrupt: InterruptFlag | None = None,
              library: ModelLibrary | None = None, program: str = "emulator", link: str = "pty") -> dict:
    """Run both variants at ``rate`` [Hz] communication points; returns the numbers that are printed.

    Writes out/hil, out/simulated (each a `cosim run` folder) and out/metadata.json;
    an interrupt stops the emulator, keeps what was written and raises Interrupted. Both runs take the
    controller's commands at once (mpc timing.compute_time = "instant", BENCH_TIMING): the bench measures what
    the link changes, and the measured computation time a paced run would otherwise wait for differs from
    run to run and machine to machine (the simulated half is not paced).
    """
    if not (rate > 0 and math.isfinite(rate)):
        raise ScenarioError(f"--rate {rate!r}: must be a finite number > 0 Hz")
    interrupt = interrupt or InterruptFlag()
    with claimed_folder(Path(out), BENCH_FILES, overwrite) as out:
        record = {"command": "hil-bench", "scenario": str(Path(scenario).resolve()), "robot": robot, "rate_hz": rate,
                  "program": program, "link": link}
        with recorded_command(out / "metadata.json", record):
            record["results"] = _bench(scenario, out, stop_time, robot, rate, interrupt, library or model_library(),
                                       program, link)
        return record["results"]


def _bench(scenario: Path, out: Path, stop_time: float, robot: str, rate: float, interrupt: InterruptFlag,
           library: ModelLibrary, program: str, link: str) -> dict:
    step = 1.0 / rate
    common = dict(stop_time=stop_time, base_step=step,
                  overrides={"plant.integrator.expected_step": step, **BENCH_TIMING}, interrupt=interrupt, library=library)
    emulator, port = start_robot(program, link, stop_time + 10.0)
    try:
        hil = run(scenario, RunOptions(out=out / "hil", hil={robot: port}, **common))
    finally:
        stop_robot(emulator)
    if not hil.finished:  # a lost link: nothing to compare the simulated half with
        raise OrchestratorError(f"the hil run {hil.status} ({hil.error}); the simulated run was not started")
    simulated = run(scenario, RunOptions(out=out / "simulated", **common))
    if not simulated.finished:
        raise OrchestratorError(f"the simulated run {simulated.status} ({simulated.error})")
    a, b = read_results(out / "hil"), read_results(out / "simulated")
    n = min(len(a["time"]), len(b["time"]))
    difference = np.sqrt(sum((a[f"plant.payload.{x}"][:n] - b[f"plant.payload.{x}"][:n]) ** 2 for x in "xyz"))
    return {"port": port, **hil.metadata["real_time"], **round_trip_summary(a[f"{robot}.link.round_trip"][1:]),
            "payload_difference_max_m": float(difference.max()),
            "payload_difference_rms_m": float(np.sqrt(np.mean(difference**2)))}


def round_trip_summary(round_trips: np.ndarray) -> dict:
    """The link's round trip [s] per exchange (the bridge's ``link.round_trip`` after each step): median, p99 and
    max. A robot that stalls (a descheduled robot program, a busy
    microcontroller) shows here, not in the master's lateness: the master waits for the answer within its step."""
    values = np.asarray(round_trips, dtype=float) if len(round_trips) else np.zeros(1)
    return {"round_trip_median_s": float(np.median(values)), "round_trip_p99_s": float(np.percentile(values, 99)),
            "round_trip_max_s": float(values.max())}
