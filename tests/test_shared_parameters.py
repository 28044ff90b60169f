"""Parameters declared once in the shipped scenarios: --set on a shared name or one component, presets, metadata."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from balloon_app.build import pack_source
from balloon_app.cli import main
from balloon_app.library import SCENARIO_SOURCES, model_library
from orchestrator.toml_scenario import load_toml_scenario

from .support import build_folder
from orchestrator.run import load_scenario


def test_no_shipped_scenario_writes_one_value_for_two_components(shipped_library):
    """A parameter set to one value in components of two different FMUs (two models of one quantity,
    such as the plant and the MPC's prediction model) must be a shared parameter. Components of one
    FMU (ugv2, ugv3) describe different things: their equal start coordinates are not a copy."""
    for source in sorted(SCENARIO_SOURCES.glob("*.toml")):
        read = load_toml_scenario(source, shipped_library)
        bound = {str(b) for p in read.shared for b in p.bindings}
        seen: dict[tuple[str, str], tuple[str, str]] = {}
        for component in read.components:
            for parameter, value in component.parameters.items():
                if f"{component.name}.{parameter}" in bound:
                    continue  # written once, as a shared parameter
                key = (parameter, repr(value))
                if key in seen and seen[key][1] != component.fmu.name:
                    pytest.fail(f"{source.name}: {parameter} = {value!r} in {seen[key][0]} and {component.name}")
                seen.setdefault(key, (component.name, component.fmu.name))


def test_the_mars_preset_gives_plant_and_controller_the_model_librarys_mars_plant(built_fmus, tmp_path):
    from cosim.parameters import mars_plant

    archive = pack_source(SCENARIO_SOURCES / "mars_tracking.toml", built_fmus["BalloonPlant"].parent, tmp_path / "m.ssp")
    scenario = load_scenario(archive)  # the .ssp alone: the bound values are in it
    mars = mars_plant()
    expected = {"balloon.mass": mars.balloon.mass, "env.g": mars.environment.g, "tether.length": mars.tethers.length,
                "env.rho_gas": mars.environment.rho_gas, "payload.tether_length": mars.payload.tether_length}
    assert scenario.preset == "mars"
    for component in ("plant", "mpc"):
        parameters = scenario.component(component).parameters
        assert {k: parameters[k] for k in expected} == pytest.approx(expected, rel=1e-15)
    assert {p.name for p in scenario.shared} >= set(expected)


@pytest.mark.parametrize("settings, plant_mass, model_mass", [
    (["--set", "balloon.mass=0.5"], 0.5, 0.5),  # a shared name: every bound parameter
    (["--set", "plant.balloon.mass=0.5"], 0.5, 0.3),  # one component: a model-mismatch study
])
def test_set_on_a_shared_name_or_on_one_component(built_fmus, tmp_path, settings, plant_mass, model_mass):
    source = tmp_path / "paper.toml"
    text = (SCENARIO_SOURCES / "paper_closed_loop.toml").read_text()
    source.write_text(text.replace('parameters = { "tether.length" = 4.0, "payload.tether_length" = 1.0 }',
                                   'parameters = { "tether.length" = 4.0, "payload.tether_length" = 1.0, '
                                   '"balloon.mass" = 0.3 }', 1))
    archive = pack_source(source, built_fmus["BalloonPlant"].parent, tmp_path / "paper.ssp")
    out = tmp_path / "run"
    assert main(["run", str(archive), "--out", str(out), "--stop-time", "0.1", "--quiet", *settings]) == 0
    record = json.loads((out / "metadata.json").read_text())["parameters"]
    assert record["components"]["plant"]["balloon.mass"] == plant_mass
    assert record["components"]["mpc"]["balloon.mass"] == model_mass
    assert record["shared"]["balloon.mass"]["bound_to"] == ["plant.balloon.mass", "mpc.balloon.mass"]


def test_info_lists_the_shared_parameters_and_their_bindings(paper_ssp, capsys):
    assert main(["info", str(paper_ssp)]) == 0
    out = capsys.readouterr().out
    assert "shared parameters (2):" in out
    assert "tether.length = 4.0 -> plant.tether.length, mpc.tether.length" in out


def test_an_unknown_name_for_set_lists_components_and_shared_parameters(paper_ssp, tmp_path, capsys):
    assert main(["run", str(paper_ssp), "--out", str(tmp_path / "x"), "--set", "balloon.colour=1"]) == 2
    err = capsys.readouterr().err
    assert "or a shared parameter (tether.length, payload.tether_length)" in err


@pytest.fixture
def shipped_library(built_fmus, fmus_for_robots, tmp_path):
    """The application's library on the session's FMUs (for every robot count a shipped scenario uses): a
    scenario's name-matching templates read its FMUs when it loads."""
    from balloon_app.build import robot_counts_used

    for robots in robot_counts_used(sorted(SCENARIO_SOURCES.glob("*.toml"))):
        fmus_for_robots(robots)
    return model_library(build_folder(built_fmus, tmp_path))


def test_every_shipped_scenario_loads_with_the_applications_library(shipped_library):
    library = shipped_library
    for source in sorted(SCENARIO_SOURCES.glob("*.toml")):
        scenario = load_scenario(Path(source), library)
        assert scenario.components, source
