"""``cosim build``: the FMUs (fmus/build.py, in its own process), one .ssp per shipped scenario and, in a
source checkout, the robot firmware's host simulation (build/firmware/ugv-firmware-sim).

The FMUs that name every robot (fmus/variants.py) are built for the paper's three robots, for
every count a shipped scenario uses (its ``counts.robots``), each into its own folder
(fmus.variants.variant_folder), and for the counts ``--robots`` asks for; a run builds the ones it lacks
(balloon_app.variants).

The FMU build runs in a subprocess because pythonfmu imports the model code
to write the model descriptions; the engine never imports it. It works from
a source checkout and from an installed wheel alike (fmus/ is package data).
"""

from __future__ import annotations

from pathlib import Path

from orchestrator.errors import ScenarioError
from orchestrator.outputs import writable_folder
from orchestrator.packing import pack_scenario
from orchestrator.run import unpack_ahead

from .firmware import firmware_sim
from .library import SCENARIO_SOURCES, model_library, source_checkout
from .variants import build_fmus


def robot_counts_used(sources: list[Path]) -> set[int]:
    """The robot counts (``counts.robots``, through their ``extends`` chains) of the scenario sources."""
    from orchestrator.toml_scenario import read_scenario_source

    from .variants import scenario_robot_count

    allowed = frozenset(model_library().component_generators)
    return {scenario_robot_count(read_scenario_source(source, allowed=allowed, search=(SCENARIO_SOURCES,))
                                 .get("counts", {}), str(source)) for source in sources}


def robot_counts_built(fmu_dir: Path) -> set[int]:
    """The robot counts of the builds in ``fmu_dir``'s subfolders (as each FMU records it, not from folder names)."""
    from fmus.variants import PER_ROBOT_COUNT, built_robot_count

    found = (built_robot_count(path) for folder in Path(fmu_dir).iterdir() if folder.is_dir()
             for path in (folder / f"{name}.fmu" for name in PER_ROBOT_COUNT) if path.is_file())
    return {count for count in found if count is not None}


def build_all(out: Path, robots: tuple[int, ...] = ()) -> list[Path]:
    """FMUs into out/fmus (for the default robot count, the shipped scenarios' counts, ``robots`` and every count
    built before into the folder, on demand or ahead: a stale build would refuse to run), every shipped scenario
    (scenarios/*.toml) into out/scenarios/NAME.ssp, each unpacked ahead into the cache of unpacked archives (so the
    first run after the build unpacks nothing)."""
    from cosim.errors import ParameterError
    from cosim.parameters import N_UGV, check_robot_count
    from fmus.variants import variant_folder

    out = Path(out)
    writable_folder(out)
    fmu_dir = writable_folder(out / "fmus")
    sources = sorted(SCENARIO_SOURCES.glob("*.toml"))
    try:
        counts = {check_robot_count(n) for n in robots} | robot_counts_used(sources) | robot_counts_built(fmu_dir)
    except ParameterError as error:
        raise ScenarioError(f"--robots: {error}") from None
    built = build_fmus(fmu_dir)
    for count in sorted(counts - {N_UGV}):
        built += build_fmus(variant_folder(fmu_dir, count), count)
    library = model_library(out)
    for source in sources:
        built.append(pack_scenario(source, out / "scenarios" / f"{source.stem}.ssp", fmu_dir, library))
        unpack_ahead(built[-1])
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
