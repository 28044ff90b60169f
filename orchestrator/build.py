"""``cosim build``: the FMUs (through fmus/build.py, in its own process) and one .ssp per scenario source.

The FMU build runs in a subprocess because pythonfmu imports the model code
to write the model descriptions; the master itself never imports it.
"""

from __future__ import annotations

import subprocess
import sys
from dataclasses import replace
from pathlib import Path

from fmpy import read_model_description

from .errors import OrchestratorError, ScenarioError
from .outputs import writable_folder
from .scenario import Endpoint, Scenario
from .ssp import pack_ssp
from .toml_scenario import load_toml_scenario

REPO = Path(__file__).resolve().parent.parent
FMU_BUILD_SCRIPT = REPO / "fmus" / "build.py"
SCENARIO_SOURCES = REPO / "scenarios"


def build_fmus(out: Path, python_fmus: bool = False) -> list[Path]:
    """Build every FMU into ``out`` (``python_fmus``: the native ones with pythonfmu too); returns their paths."""
    if not FMU_BUILD_SCRIPT.exists():
        raise ScenarioError(f"{FMU_BUILD_SCRIPT} not found: `cosim build` runs from a source checkout")
    command = [sys.executable, str(FMU_BUILD_SCRIPT), "--out", str(out), *(["--python"] if python_fmus else [])]
    completed = subprocess.run(command, capture_output=True, text=True, check=False)
    if completed.returncode != 0:
        raise OrchestratorError(f"FMU build failed:\n{completed.stderr.strip()[-3000:]}")
    return [Path(line) for line in completed.stdout.split()]


def variable_types(scenario: Scenario):
    """Function Endpoint -> FMI type, from the model descriptions of the scenario's FMUs."""
    types: dict[str, dict[str, str]] = {}
    for component in scenario.components:
        md = read_model_description(str(component.fmu))
        types[component.name] = {v.name: v.type for v in md.modelVariables}

    def variable_type(endpoint: Endpoint) -> str:
        try:
            return types[endpoint.component][endpoint.variable]
        except KeyError:
            raise ScenarioError(f"{scenario.name}: {endpoint} does not exist in its FMU") from None

    return variable_type


def pack_scenario(source: Path, fmu_dir: Path, out: Path) -> Path:
    """Pack a TOML scenario into ``out`` (.ssp), taking its FMUs by file name from ``fmu_dir``."""
    scenario = load_toml_scenario(source)
    components = tuple(replace(c, fmu=fmu_dir / c.fmu.name) for c in scenario.components)
    scenario = replace(scenario, components=components)
    return pack_ssp(scenario, out, variable_types(scenario))


def build_all(out: Path, python_fmus: bool = False) -> list[Path]:
    """FMUs into out/fmus, every scenarios/*.toml into out/scenarios/NAME.ssp."""
    writable_folder(Path(out))
    fmu_dir = writable_folder(Path(out) / "fmus")
    built = build_fmus(fmu_dir, python_fmus)
    for source in sorted(SCENARIO_SOURCES.glob("*.toml")):
        built.append(pack_scenario(source, fmu_dir, Path(out) / "scenarios" / f"{source.stem}.ssp"))
    return built
