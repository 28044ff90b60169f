"""``cosim pack``: a TOML scenario packed into an .ssp archive with its FMUs (orchestrator.ssp)."""

from __future__ import annotations

from pathlib import Path

from .application import ModelLibrary
from .errors import ScenarioError
from .scenario import Endpoint, Scenario
from .ssp import VariableType, pack_ssp
from .toml_scenario import load_toml_scenario


def variable_types(scenario: Scenario) -> VariableType:
    """Function Endpoint -> FMI type, from the model descriptions of the scenario's FMUs."""
    from fmpy import read_model_description

    missing = sorted({str(c.fmu) for c in scenario.components if not c.fmu.exists()})
    if missing:
        raise ScenarioError(f"{scenario.name}: FMU file(s) not found: {', '.join(missing)} (build them first)")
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


def pack_scenario(source: Path, out: Path, fmu_dir: Path | None = None, library: ModelLibrary | None = None) -> Path:
    """Pack a TOML scenario into ``out`` (.ssp); ``fmu_dir``: take its FMUs by file name from there (also the
    ones its name-matching templates read while it loads)."""
    library = library or ModelLibrary()
    scenario = load_toml_scenario(Path(source), library, fmu_dir)
    return pack_ssp(scenario, Path(out), variable_types(scenario), library.missing_fmu_hint)
