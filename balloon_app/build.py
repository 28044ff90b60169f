"""``cosim build``: the FMUs (fmus/build.py, in its own process), one .ssp per shipped scenario and, in a
source checkout, the robot firmware's host simulation (build/firmware/ugv-firmware-sim).

The FMUs that name every robot (fmus/variants.py) are built for the paper's three robots, for
every count a shipped scenario uses (its ``BalloonPlant6.fmu``), and for the counts ``--robots``
asks for.

The FMU build runs in a subprocess because pythonfmu imports the model code
to write the model descriptions; the engine never imports it. It works from
a source checkout and from an installed wheel alike (fmus/ is package data).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from orchestrator.errors import OrchestratorError, ScenarioError
from orchestrator.outputs import writable_folder
from orchestrator.packing import pack_scenario

from .firmware import firmware_sim
from .library import SCENARIO_SOURCES, model_library, source_checkout


def build_fmus(out: Path, python_fmus: bool = False, robots: int | None = None) -> list[Path]:
    """Build FMUs into ``out`` (``python_fmus``: the native ones with pythonfmu too); returns their paths.

    ``robots`` None: every FMU, for the default robot count; a count: only the FMUs that depend on it.
    """
    from fmus.variants import PER_ROBOT_COUNT

    counted = [] if robots is None else ["--robots", str(robots), *PER_ROBOT_COUNT]
    command = [sys.executable, "-m", "fmus.build", "--out", str(out), *(["--python"] if python_fmus else []), *counted]
    try:
        completed = subprocess.run(command, capture_output=True, text=True, check=False)
    except OSError as error:
        raise OrchestratorError(f"FMU build could not start: {error}") from None
    if completed.returncode != 0:
        raise OrchestratorError(f"FMU build failed:\n{completed.stderr.strip()[-3000:]}")
    return [Path(line) for line in completed.stdout.split()]


def robot_counts_used(sources: list[Path]) -> set[int]:
    """The robot counts of the per-count FMUs (fmus/variants.py) the scenario sources name."""
    import tomllib

    from fmus.variants import robot_count_of

    counts = set()
    for source in sources:
        for component in tomllib.loads(source.read_text()).get("components", {}).values():
            count = robot_count_of(str(component.get("fmu", "")))
            if count is not None:
                counts.add(count)
    return counts


def build_all(out: Path, python_fmus: bool = False, robots: tuple[int, ...] = ()) -> list[Path]:
    """FMUs into out/fmus (for the default robot count, the shipped scenarios' counts and ``robots``), every
    shipped scenario (scenarios/*.toml) into out/scenarios/NAME.ssp."""
    from cosim.errors import ParameterError
    from cosim.parameters import N_UGV, check_robot_count

    out = Path(out)
    writable_folder(out)
    fmu_dir = writable_folder(out / "fmus")
    sources = sorted(SCENARIO_SOURCES.glob("*.toml"))
    try:
        counts = {check_robot_count(n) for n in robots} | robot_counts_used(sources)
    except ParameterError as error:
        raise ScenarioError(f"--robots: {error}") from None
    built = build_fmus(fmu_dir, python_fmus)
    for count in sorted(counts - {N_UGV}):
        built += build_fmus(fmu_dir, python_fmus, count)
    library = model_library(out)
    for source in sources:
        built.append(pack_scenario(source, out / "scenarios" / f"{source.stem}.ssp", fmu_dir, library))
    if source_checkout() is not None:  # the robot firmware's host simulation (firmware/ is not in the wheel)
        built.append(firmware_sim(out / "firmware"))
    return built


def scenario_summaries() -> list[tuple[str, str]]:
    """(name, description) of every shipped scenario source."""
    import tomllib

    return [(source.stem, str(tomllib.loads(source.read_text()).get("description", "")))
            for source in sorted(SCENARIO_SOURCES.glob("*.toml"))]


def require_sources() -> None:
    """ScenarioError if the package data is missing (a broken installation)."""
    if not SCENARIO_SOURCES.is_dir():
        raise ScenarioError(f"{SCENARIO_SOURCES}: the shipped scenarios are missing (reinstall balloon-cosim)")


def pack_source(source: Path, fmu_dir: Path, out: Path) -> Path:
    """Pack one scenario source into ``out`` (.ssp) with the FMUs of ``fmu_dir`` and this application's presets."""
    return pack_scenario(Path(source), Path(out), Path(fmu_dir), model_library(Path(fmu_dir).parent))
