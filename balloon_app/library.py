"""Where the balloon application keeps its files, and what it offers the engine's scenarios.

Package data (shipped in the wheel): scenarios/*.toml, scenarios/events,
scenarios/campaigns, data/synthetic. Built files (FMUs, .ssp archives) go to the
build folder: $COSIM_BUILD_DIR if set, else ``build/`` of a source checkout,
else $XDG_DATA_HOME/balloon-cosim/build (default ~/.local/share/balloon-cosim/build).
"""

from __future__ import annotations

import os
from functools import partial
from pathlib import Path

from orchestrator.application import HardwareBridge, ModelLibrary

from .verdict import CRITERIA, judge_run

PACKAGE = Path(__file__).resolve().parent
SCENARIO_SOURCES = PACKAGE / "scenarios"
SYNTHETIC_LOGS = PACKAGE / "data" / "synthetic"
#: The distribution this application is installed as (its version goes into metadata.json).
DISTRIBUTION = "balloon-cosim"
#: In a run paced in real time (--real-time, --hil) the controller's command waits for its measured solve time
#: (Mpc.fmu's timing.compute_time, cosim.controllers.timing), as on a real controller.
PACED_PARAMETERS = {"timing.compute_time": "measured"}
#: The controller's sample period: Mpc.fmu's communication step must divide it.
SAMPLE_PARAMETERS = ("mpc.sample_time",)
#: The serial-link bridge that stands in for a simulated robot (--hil), and the FMU it replaces.
HARDWARE_BRIDGE = HardwareBridge(fmu="UgvSerialBridge.fmu", replaces=("Ugv.fmu",), port_parameter="port")


def source_checkout() -> Path | None:
    """The checkout this package runs from (it holds pyproject.toml and fmus/build.py), if any."""
    root = PACKAGE.parent
    return root if (root / "pyproject.toml").exists() and (root / "fmus" / "build.py").exists() else None


def default_build_folder() -> Path:
    """$COSIM_BUILD_DIR; else build/ of the checkout; else the user's data folder."""
    if os.environ.get("COSIM_BUILD_DIR"):
        return Path(os.environ["COSIM_BUILD_DIR"])
    checkout = source_checkout()
    if checkout is not None:
        return checkout / "build"
    data = os.environ.get("XDG_DATA_HOME") or str(Path.home() / ".local" / "share")
    return Path(data) / "balloon-cosim" / "build"


def preset(name: str) -> dict[str, object]:
    """The model library's preset ``name`` as shared-parameter values (cosim.presets)."""
    from cosim.presets import preset_values

    return preset_values(name)


def model_library(build: Path | None = None) -> ModelLibrary:
    """The ModelLibrary the balloon scenarios run with: presets, FMU and scenario folders, the bridge."""
    from cosim.presets import PRESETS

    from .formation import formation
    from .variants import MISSING_FMU_HINT, robot_count_fmu

    build = Path(build) if build is not None else default_build_folder()
    return ModelLibrary(presets={name: partial(preset, name) for name in PRESETS}, fmu_folders=(build / "fmus",),
                        scenario_folders=(build / "scenarios",), hardware=HARDWARE_BRIDGE, judge=judge_run,
                        task_criteria=tuple(CRITERIA), paced_parameters=PACED_PARAMETERS,
                        sample_parameters=SAMPLE_PARAMETERS, component_generators={"formation": formation},
                        source_folders=(SCENARIO_SOURCES,), fmu_provider=partial(robot_count_fmu, build / "fmus"),
                        missing_fmu_hint=MISSING_FMU_HINT)
