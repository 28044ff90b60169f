"""The FMUs for a scenario's robot count: found, or built on first use (ModelLibrary.fmu_provider).

A scenario states its robot count once, ``counts = { robots = N }``, and names the FMUs by their plain file
names (``BalloonPlant.fmu``, ``Mpc.fmu``). BalloonPlant, Mpc and Profile are built per count
(fmus/variants.py): for N robots the application takes the build that records N, looking in each FMU folder's
``robots-N`` subfolder and in the folder itself, and builds it into its own FMU folder's subfolder if none
is found (once: concurrent runs wait for the first one's build). ``cosim build --robots N`` builds it ahead.
"""

from __future__ import annotations

import fcntl
import os
import subprocess
import sys
import tempfile
from collections.abc import Mapping
from pathlib import Path

from orchestrator.errors import OrchestratorError, ScenarioError
from orchestrator.interrupts import HANDLED_SIGNALS, Interrupted

#: What a user does about an FMU file that is not found (ModelLibrary.missing_fmu_hint).
MISSING_FMU_HINT = "run `cosim build`"
#: The count a scenario's ``counts`` table gives the robots under.
COUNT_NAME = "robots"


def build_fmus(out: Path, robots: int | None = None) -> list[Path]:
    """Build FMUs into ``out`` in a process of their own (``python -m fmus.build``); returns their paths.

    ``robots`` None: every FMU, for the default robot count; a count: only the FMUs that depend on it, for it.
    The build writes into a scratch folder in ``out`` and each finished FMU is then moved into place, so an
    interrupted or failed build leaves no half-written FMU (and no scratch folder). A build stopped by a signal
    (a terminal's Ctrl-C reaches it too) is Interrupted, not a failure.
    """
    from fmus.variants import PER_ROBOT_COUNT

    out.mkdir(parents=True, exist_ok=True)
    counted = [] if robots is None else ["--robots", str(robots), *PER_ROBOT_COUNT]
    with tempfile.TemporaryDirectory(prefix=".building-", dir=out) as scratch:
        command = [sys.executable, "-m", "fmus.build", "--out", scratch, *counted]
        try:
            completed = subprocess.run(command, capture_output=True, text=True, check=False)
        except OSError as error:
            raise OrchestratorError(f"FMU build could not start: {error}") from None
        if -completed.returncode in HANDLED_SIGNALS:
            raise Interrupted(-completed.returncode, f"while building the FMUs into {out}: none was built")
        if completed.returncode != 0:
            raise OrchestratorError(f"FMU build failed:\n{completed.stderr.strip()[-3000:]}")
        built = []
        for line in completed.stdout.split():
            target = out / Path(line).name
            os.replace(line, target)
            built.append(target)
    return built


def scenario_robot_count(counts: Mapping[str, int], where: str) -> int:
    """The scenario's robot count (counts.robots; the paper's three if it gives none); ScenarioError naming the
    allowed counts otherwise."""
    from cosim.errors import ParameterError
    from cosim.parameters import N_UGV, check_robot_count

    try:
        return check_robot_count(counts.get(COUNT_NAME, N_UGV))
    except ParameterError as error:
        raise ScenarioError(f"{where}: counts.{COUNT_NAME}: {error}") from None


def robot_count_fmu(own_folder: Path, name: str, counts: Mapping[str, int], folders: tuple[Path, ...]) -> Path | None:
    """The FMU file ``name`` built for the scenario's robot count (module docstring), or None for an FMU that
    does not depend on the count (the engine then looks for it in ``folders``); ``own_folder``: where a missing
    build for another count is made (this application's FMU folder)."""
    from cosim.parameters import N_UGV
    from fmus.variants import PER_ROBOT_COUNT, built_robot_count, variant_folder

    if Path(name).stem not in PER_ROBOT_COUNT or Path(name).name != name:
        return None
    robots = scenario_robot_count(counts, f"{name} is built per robot count")
    found = find_built(name, robots, folders)
    if found is not None:
        return found
    if robots == N_UGV:  # the default build is made by `cosim build`, not on demand
        other = next(((p, n) for folder in folders for p in [Path(folder) / name]
                      for n in [built_robot_count(p) if p.is_file() else None] if n not in (None, robots)), None)
        if other is not None:
            raise ScenarioError(f"{other[0]} is built for {other[1]} robots; the scenario has {robots} "
                                f"(counts.{COUNT_NAME}; the build for {robots} goes in the FMU folder itself)")
        return None
    target = variant_folder(own_folder, robots)
    target.mkdir(parents=True, exist_ok=True)
    with open(target / ".build-lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # one build per folder; a run waiting here then finds it built
        if built_robot_count(target / name) != robots:
            print(f"building {', '.join(PER_ROBOT_COUNT)} for {robots} robots into {target} (once; `cosim build "
                  f"--robots {robots}` builds them ahead)", file=sys.stderr, flush=True)
            try:
                build_fmus(target, robots=robots)
            except Interrupted:
                raise
            except OrchestratorError as error:
                raise ScenarioError(f"{name} for {robots} robots: {error}") from None
    return target / name


def find_built(name: str, robots: int, folders: tuple[Path, ...]) -> Path | None:
    """The first file ``name`` recording a build for ``robots`` robots, in each folder's variant subfolder or
    the folder itself; None if none does."""
    from fmus.variants import built_robot_count, variant_folder

    for folder in folders:
        for candidate in dict.fromkeys((variant_folder(folder, robots) / name, Path(folder) / name)):
            if candidate.is_file() and built_robot_count(candidate) == robots:
                return candidate
    return None
