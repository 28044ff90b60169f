"""Connection templates and composition in the engine (orchestrator.templates, orchestrator.toml_scenario):
the indexed and the name-matching forms, components written once for many indices, ``extends``, their
errors (naming the template and the expansion), and the packed archive that libcosim reads flat."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from orchestrator.errors import ScenarioError
from orchestrator.results import read_results
from orchestrator.toml_scenario import load_toml_scenario

from .test_run_and_cli import write_toml

#: mux.ch{i}.u = i t -> gain{i} (k = 10 i) -> mux.ch{i}.y; mux.total = sum_i 10 i * i (t - 2h): under Jacobi a
#: value waits one step at each of the two hops; ramp{i} -> counter{i} by the indexed form.
CHANNELS = """
name = "channels"
base_step = 0.1
stop_time = 1.0
fmu_dir = "MOCKS"
counts = { channels = 3 }

[[templates]]
name = "to the gains"
for = { i = "1..channels" }
match = "mux.ch{i}.* -> gain{i}.*"

[[templates]]
name = "back to the mux"
for = { i = "1..channels" }
match = "gain{i}.* -> mux.ch{i}.*"

[[templates]]
name = "ramps"
for = { i = "1..channels" }
connections = ["ramp{i}.y -> counter{i}.u"]

[components.mux]
fmu = "Mux.fmu"

[components."gain{i}"]
for = { i = "1..channels" }
fmu = "Gain.fmu"

[components."ramp{i}"]
for = { i = "1..channels" }
fmu = "Ramp.fmu"

[components."counter{i}"]
for = { i = "1..channels" }
fmu = "Counter.fmu"
"""


@pytest.fixture
def channels(tmp_path, mock_fmus):
    return write_toml(tmp_path / "channels.toml", mock_fmus, CHANNELS)


def test_both_template_forms_expand_to_the_connections_written_out(channels):
    scenario = load_toml_scenario(channels)
    written = {str(c) for c in scenario.connections}
    expected = {f"mux.ch{i}.u -> gain{i}.u" for i in (1, 2, 3)} | {f"gain{i}.y -> mux.ch{i}.y" for i in (1, 2, 3)}
    expected |= {f"ramp{i}.y -> counter{i}.u" for i in (1, 2, 3)}
    assert written == expected and len(scenario.connections) == 9
    assert [c.name for c in scenario.components] == ["mux", "gain1", "gain2", "gain3", "ramp1", "ramp2", "ramp3",
                                                       "counter1", "counter2", "counter3"]
    assert [d.split(" (")[0] for d, _ in scenario.templates] == ["to the gains", "back to the mux", "ramps"]


def test_a_templated_scenario_runs_and_its_values_flow_through_every_expansion(channels, tmp_path, mock_fmus):
    from orchestrator.cli import main

    out = tmp_path / "run"
    sets = [f"gain{i}.k={10 * i}" for i in (1, 2, 3)]
    assert main(["run", str(channels), "--out", str(out), "--quiet", *[a for s in sets for a in ("--set", s)]]) == 0
    d = read_results(out)
    t = d["time"]
    delayed = np.maximum(t - 0.2, 0.0)  # two hops, one base step each (Jacobi)
    assert np.allclose(d["mux.total"], sum(10 * i * i for i in (1, 2, 3)) * delayed, atol=1e-9)


def test_cosim_info_shows_the_templates_and_their_expansion(channels):
    done = subprocess.run([sys.executable, "-m", "orchestrator", "info", str(channels)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "connections (9: 0 written, 9 from templates)" in done.stdout
    assert "templates (3):" in done.stdout
    assert "  to the gains (i = 1..3): mux.ch{i}.* -> gain{i}.* -> 3 connections" in done.stdout
    assert "    mux.ch2.u -> gain2.u" in done.stdout


def test_a_packed_templated_scenario_is_flat_and_libcosim_runs_it(channels, tmp_path):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver

    archive = tmp_path / "channels.ssp"
    done = subprocess.run([sys.executable, "-m", "orchestrator", "pack", str(channels), "--out", str(archive)],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    execution = CosimExecution.from_ssp_file(str(archive), step_size=int(0.1e9))
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    index = {i.name.decode(): i.index for i in execution.slave_infos()}
    refs = {name: {v.name.decode(): v.reference for v in execution.slave_variables(index[name])} for name in index}
    for k, i in enumerate((1, 2, 3)):
        reference = refs[f"gain{i}"]["k"]
        execution.real_initial_value(index[f"gain{i}"], reference, 10.0 * i)
    for _ in range(10):
        assert execution.step()
    total = observer.last_real_values(index["mux"], [refs["mux"]["total"]])[0]
    assert total > 0 and len(index) == 10


def test_a_scenario_extends_another_and_overrides_counts_components_and_settings(channels, tmp_path, mock_fmus):
    child = tmp_path / "two.toml"
    child.write_text('extends = "channels"\nname = "two"\nstop_time = 0.5\ncounts = { channels = 2 }\n'
                     'connections = ["ramp1.y -> mux.ch3.y"]\n'
                     '[components.ramp1]\nparameters = { slope = 4.0 }\n')
    scenario = load_toml_scenario(child)
    assert scenario.name == "two" and scenario.stop_ns == 500_000_000
    assert [c.name for c in scenario.components if c.name.startswith("gain")] == ["gain1", "gain2"]
    assert scenario.component("ramp1").parameters == {"slope": 4.0}
    assert "ramp1.y -> mux.ch3.y" in {str(c) for c in scenario.connections}
    assert len(scenario.connections) == 7  # 2 + 2 + 2 from the templates, 1 added
    grandchild = tmp_path / "grand.toml"
    grandchild.write_text('extends = "two.toml"\nname = "grand"\n')
    assert load_toml_scenario(grandchild).stop_ns == 500_000_000


@pytest.mark.parametrize("change, message", [
    (('match = "mux.ch{i}.* -> gain{i}.*"', 'match = "mux.ch{i}.* -> gain{i}.z*"'),
     "template 'to the gains', i = 1: match 'mux.ch1.* -> gain1.z*': no output of mux matches an input of gain1"),
    (('match = "mux.ch{i}.* -> gain{i}.*"', 'match = "mux.ch{i} -> gain{i}"'),
     "template 'to the gains', i = 1: match 'mux.ch1 -> gain1' must read 'a.PREFIX* -> b.PREFIX*'"),
    (('connections = ["ramp{i}.y -> counter{i}.u"]', 'connections = ["ramp{j}.y -> counter{i}.u"]'),
     "template 'ramps', i = 1: 'ramp{j}.y -> counter{i}.u' names {j}, which is neither an index nor a count"),
    (('connections = ["ramp{i}.y -> counter{i}.u"]', 'connections = ["ramp{i}.y counter{i}.u"]'),
     "template 'ramps', i = 1: 'ramp1.y counter1.u' must read 'source.output -> target.input'"),
    (('for = { i = "1..channels" }\nconnections', 'for = { i = "1..lanes" }\nconnections'),
     "template 'ramps': for.i: 'lanes' in '1..lanes' is neither a number nor a count (counts: channels)"),
    (('name = "ramps"', 'name = "ramps"\nmatch = "a.* -> b.*"'), "template 'ramps': give either connections"),
    (('counts = { channels = 3 }', 'counts = { channels = -1 }'), "counts.channels = -1: must be a whole number >= 0"),
    (('[components."ramp{i}"]\nfor = { i = "1..channels" }', '[components."ramp{i}"]\nfor = { i = "1..channels", j = "1..2" }'),
     "components.ramp{i}: for must name one index"),
])
def test_template_errors_name_the_template_and_the_expansion(tmp_path, mock_fmus, change, message):
    old, new = change
    assert old in CHANNELS
    path = write_toml(tmp_path / "bad.toml", mock_fmus, CHANNELS.replace(old, new, 1))
    with pytest.raises(ScenarioError, match=None) as caught:
        load_toml_scenario(path)
    assert message in str(caught.value)


def test_a_template_connection_to_a_missing_variable_is_refused_like_a_written_one(tmp_path, mock_fmus):
    from orchestrator.master import Simulation

    path = write_toml(tmp_path / "bad.toml", mock_fmus,
                      CHANNELS.replace('["ramp{i}.y -> counter{i}.u"]', '["ramp{i}.y -> counter{i}.v"]'))
    with pytest.raises(ScenarioError, match="component 'counter2' has no variable 'v'"):
        Simulation(load_toml_scenario(path))


@pytest.mark.parametrize("extends, message", [
    ("nowhere", "extends = 'nowhere': no scenario source"),
    ("loop_a", "makes a circle"),
])
def test_extends_errors(tmp_path, extends, message):
    (tmp_path / "loop_a.toml").write_text('extends = "loop_b"\nbase_step = 0.1\ncomponents = {}\n')
    (tmp_path / "loop_b.toml").write_text('extends = "loop_a"\n')
    child = tmp_path / "child.toml"
    child.write_text(f'extends = "{extends}"\n')
    with pytest.raises(ScenarioError, match=message):
        load_toml_scenario(child)


def test_the_applications_fmu_provider_chooses_the_fmu_for_the_scenarios_counts(channels, tmp_path, mock_fmus):
    """ModelLibrary.fmu_provider gets each file name with the scenario's counts and the folders searched; what it
    returns is used (here Gain.fmu from a folder of its own per channel count), None leaves the engine's search."""
    import shutil

    from orchestrator.application import ModelLibrary

    variant = tmp_path / "channels-3"
    variant.mkdir()
    shutil.copy(mock_fmus["Gain"], variant / "Gain.fmu")
    asked = []

    def provide(name, counts, folders):
        asked.append((name, dict(counts), folders[0]))
        return tmp_path / f"channels-{counts['channels']}" / name if name == "Gain.fmu" else None

    scenario = load_toml_scenario(channels, ModelLibrary(fmu_provider=provide))
    paths = {c.name: c.fmu for c in scenario.components}
    assert {paths[f"gain{i}"] for i in (1, 2, 3)} == {(variant / "Gain.fmu").resolve()}
    assert paths["mux"] == (mock_fmus["Ramp"].parent / "Mux.fmu").resolve()
    assert ("Gain.fmu", {"channels": 3}, mock_fmus["Ramp"].parent.resolve()) in asked


def test_a_missing_fmu_is_reported_with_the_applications_hint(tmp_path, mock_fmus):
    from orchestrator.application import ModelLibrary
    from orchestrator.run import RunOptions, run

    library = ModelLibrary(missing_fmu_hint="run `mytool build`")
    lost_mux = write_toml(tmp_path / "lost.toml", mock_fmus, CHANNELS.replace('fmu = "Mux.fmu"', 'fmu = "Lost.fmu"'))
    with pytest.raises(ScenarioError, match=r"template needs the variables of mux's FMU.*Lost.fmu \(run `mytool build`\)"):
        run(lost_mux, RunOptions(out=tmp_path / "run", library=library))
    lost_ramp = write_toml(tmp_path / "lost2.toml", mock_fmus, CHANNELS.replace('fmu = "Ramp.fmu"', 'fmu = "Lost.fmu"'))
    with pytest.raises(ScenarioError, match=r"FMU file\(s\) not found: .*Lost.fmu \(run `mytool build`\)"):
        run(lost_ramp, RunOptions(out=tmp_path / "run", library=library))
    with pytest.raises(ScenarioError, match=r"Lost.fmu \(build it first\)"):  # the engine's own words
        run(lost_ramp, RunOptions(out=tmp_path / "run"))
    assert not (tmp_path / "run").exists()
