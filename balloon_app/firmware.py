"""The robot firmware (firmware/, C) from Python: building it, and starting its host simulation.

``make -C firmware`` is the one build description; this module runs it into
the build folder's ``firmware/`` and starts ``ugv-firmware-sim`` like the
Python robot emulator (cosim.emulator): in its own process, serving the wire
protocol on a new pseudo-terminal or on a TCP port of 127.0.0.1, the first line
of its output saying where. The firmware sources ship with a source checkout,
not with the wheel.
"""

from __future__ import annotations

import os
import shlex
import shutil
import signal
import subprocess
import sys
from pathlib import Path

from orchestrator.errors import OrchestratorError, ScenarioError

from .library import default_build_folder, source_checkout

#: The robot programs hil-bench can put in place of ugv2.
ROBOT_PROGRAMS: tuple[str, ...] = ("emulator", "firmware")
#: How the program is reached: a pseudo-terminal (a serial port's stand-in) or TCP on 127.0.0.1.
LINKS: tuple[str, ...] = ("pty", "tcp")


def firmware_sources() -> Path:
    """firmware/ of the source checkout (ScenarioError without one)."""
    checkout = source_checkout()
    if checkout is None or not (checkout / "firmware" / "Makefile").exists():
        raise ScenarioError("the robot firmware is built from a source checkout (firmware/ is not in the package); "
                            "clone the repository and run `make -C firmware`")
    return checkout / "firmware"


def make_firmware(targets: tuple[str, ...], out: Path | None = None) -> Path:
    """``make -C firmware TARGETS OUT=...``; returns the output folder (OrchestratorError with make's message)."""
    from cosim.clib import c_compiler, no_compiler_reason

    out = Path(out) if out is not None else default_build_folder() / "firmware"
    compiler = c_compiler()
    if shutil.which("make") is None or compiler is None:
        reason = "no `make` on PATH" if shutil.which("make") is None else no_compiler_reason()
        raise OrchestratorError(f"building the firmware needs `make` and a C compiler: {reason}")
    done = subprocess.run(["make", "-s", "-C", str(firmware_sources()), f"OUT={out.resolve()}",
                           f"CC={shlex.join(compiler)}", *targets],
                          capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise OrchestratorError(f"make {' '.join(targets)} in firmware/ failed:\n{(done.stderr or done.stdout)[-3000:]}")
    return out


def firmware_sim(out: Path | None = None) -> Path:
    """The host simulation's executable, built if it is missing or older than its sources."""
    return make_firmware(("sim",), out) / "ugv-firmware-sim"


#: How long a robot program gets to end after SIGTERM before it is killed [s].
STOP_GRACE_S = 5.0


def stop_robot(process: subprocess.Popen) -> None:
    """End a robot program started by start_robot: SIGTERM, then, if it has not ended within STOP_GRACE_S (a
    stopped or hung process), SIGKILL to its whole process group (its own session). Never raises."""
    if process.poll() is None:
        process.terminate()
        try:
            process.wait(timeout=STOP_GRACE_S)
        except subprocess.TimeoutExpired:
            try:
                os.killpg(process.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                process.kill()
            process.wait()
    for stream in (process.stdout, process.stderr):
        if stream is not None:
            stream.close()


def start_robot(program: str, link: str, duration: float, extra: list[str] = ()) -> tuple[subprocess.Popen, str]:
    """Start ``program`` (ROBOT_PROGRAMS) on ``link`` (LINKS) for ``duration`` [s]: the process and the port
    (a device path or a pyserial URL) the bridge connects to."""
    if program not in ROBOT_PROGRAMS:
        raise ScenarioError(f"--robot {program!r}: allowed: {', '.join(ROBOT_PROGRAMS)}")
    if link not in LINKS:
        raise ScenarioError(f"--link {link!r}: allowed: {', '.join(LINKS)}")
    if program == "emulator":
        if link == "tcp":
            raise ScenarioError("--robot emulator serves a pseudo-terminal only: use --link pty, or --robot firmware")
        command = [sys.executable, "-m", "cosim.emulator"]
    else:
        command = [str(firmware_sim()), *(["--tcp", "0"] if link == "tcp" else [])]
    process = subprocess.Popen([*command, "--duration", str(duration), *extra], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True,
                               start_new_session=True)  # a Ctrl-C at the terminal reaches the master, which stops it
    port = process.stdout.readline().strip()
    if not port:
        process.kill()
        raise OrchestratorError(f"the robot {program} did not start: {process.stderr.read().strip()}")
    return process, port
