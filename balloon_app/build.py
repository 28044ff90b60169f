"""``cosim build``: the FMUs (fmus/build.py, in its own process), one .ssp per shipped scenario and, in a
source checkout, the robot firmware's host simulation (build/firmware/ugv-firmware-sim).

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


def build_fmus(out: Path, python_fmus: bool = False) -> list[Path]:
    """Build every FMU into ``out`` (``python_fmus``: the native ones with pythonfmu too); returns their paths."""
    command = [sys.executable, "-m", "fmus.build", "--out", str(out), *(["--python"] if python_fmus else [])]
    try:
        completed = subprocess.run(command, capture_output=True, text=True, check=False)
    except OSError as error:
        raise OrchestratorError(f"FMU build could not start: {error}") from None
    if completed.returncode != 0:
        raise OrchestratorError(f"FMU build failed:\n{completed.stderr.strip()[-3000:]}")
    return [Path(line) for line in completed.stdout.split()]


def build_all(out: Path, python_fmus: bool = False) -> list[Path]:
    """FMUs into out/fmus, every shipped scenario (scenarios/*.toml) into out/scenarios/NAME.ssp."""
    out = Path(out)
    writable_folder(out)
    fmu_dir = writable_folder(out / "fmus")
    built = build_fmus(fmu_dir, python_fmus)
    library = model_library(out)
    for source in sorted(SCENARIO_SOURCES.glob("*.toml")):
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
