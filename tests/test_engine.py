"""The engine alone: its whole command line on the mock FMUs, shared parameters, and no balloon inside it."""

from __future__ import annotations

import ast
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from orchestrator.results import read_results

ENGINE = Path(__file__).resolve().parent.parent / "orchestrator"
COSIM_ENGINE = [sys.executable, "-m", "orchestrator"]
#: Words of the balloon system: its components, variables, model and application.
SYSTEM_WORDS = re.compile(r"balloon|payload|tether|ugv|mpc|plant|\bwind\b|robot|mecanum|emulator|mars|paper|helium|"
                          r"buoyan|BalloonPlant|hil-bench|validate-model", re.IGNORECASE)

#: ramp -> g1 -> g2, Gauss-Seidel: g2.y = k1 k2 ramp.y in every row. One shared gain for both.
LOOP = """
name = "gain_chain"
base_step = 0.1
stop_time = 1.0
algorithm = "gauss-seidel"
order = ["ramp", "g1", "g2"]
fmu_dir = "MOCKS"
connections = ["ramp.y -> g1.u", "g1.y -> g2.u"]

[shared]
parameters = { gain = { value = 2.0, bind = ["g1.k", "g2.k"] } }

[components.ramp]
fmu = "Ramp.fmu"
parameters = { slope = 1.5 }

[components.g1]
fmu = "Gain.fmu"

[components.g2]
fmu = "Gain.fmu"
"""


def engine(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    """The engine's command line, without any application."""
    return subprocess.run([*COSIM_ENGINE, *map(str, args)], capture_output=True, text=True, cwd=cwd, timeout=600)


@pytest.fixture()
def loop(tmp_path, mock_fmus) -> Path:
    path = tmp_path / "loop.toml"
    path.write_text(LOOP.replace("MOCKS", str(mock_fmus["Gain"].parent)))
    return path


def test_the_engine_names_nothing_of_the_balloon_system():
    offending = [f"{path.name}:{k}: {line.strip()}" for path in sorted(ENGINE.glob("*.py"))
                 for k, line in enumerate(path.read_text().splitlines(), start=1) if SYSTEM_WORDS.search(line)]
    assert not offending, "\n".join(offending)


def test_the_engine_imports_neither_the_model_library_nor_the_application():
    imported = set()
    for path in ENGINE.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                imported |= {alias.name.split(".")[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                imported.add(node.module.split(".")[0])
    assert not imported & {"cosim", "balloon_app", "fmus"}


def test_no_module_imports_another_modules_private_name():
    root = ENGINE.parent
    offending = []
    for folder in ("orchestrator", "balloon_app", "src/cosim", "fmus", "tests", "bench"):
        for path in (root / folder).rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, ast.ImportFrom):
                    offending += [f"{path.relative_to(root)}: {node.module}.{a.name}" for a in node.names
                                  if a.name.startswith("_") and a.name != "__future__" and node.module != "__future__"]
    assert not offending, offending


def test_engine_cli_on_mock_fmus_pack_info_validate_run_plot(loop, tmp_path):
    archive = tmp_path / "loop.ssp"
    packed = engine("pack", loop, "--out", archive)
    assert packed.returncode == 0, packed.stderr
    info = engine("info", archive)
    assert info.returncode == 0, info.stderr
    assert "gain = 2.0 -> g1.k, g2.k" in info.stdout
    checked = engine("validate", archive, "--set", "gain=3")
    assert checked.returncode == 0 and "valid (3 components, 2 connections)" in checked.stdout, checked.stderr
    for label, settings, (k1, k2) in (("declared", [], (2.0, 2.0)), ("shared", ["--set", "gain=3"], (3.0, 3.0)),
                                      ("one", ["--set", "gain=3", "--set", "g1.k=5"], (5.0, 3.0))):
        out = tmp_path / label
        ran = engine("run", archive, "--out", out, *settings, "--plot")
        assert ran.returncode == 0, ran.stderr
        d = read_results(out)
        moving = d["ramp.y"] > 0
        assert moving.sum() == 10
        np.testing.assert_allclose(d["g2.y"][moving] / d["ramp.y"][moving], k1 * k2, rtol=1e-12)
        meta = json.loads((out / "metadata.json").read_text())
        assert meta["parameters"]["components"]["g1"]["k"] == k1 and meta["parameters"]["components"]["g2"]["k"] == k2
        assert meta["parameters"]["shared"]["gain"]["bound_to"] == ["g1.k", "g2.k"]
        assert sorted(p.name for p in out.glob("*.png")) == ["g1.png", "g2.png", "ramp.png"]  # the generic figures


def test_engine_cli_refuses_what_only_an_application_offers(loop, tmp_path):
    hil = engine("run", loop, "--out", tmp_path / "h", "--hil", "g1=/dev/null")
    assert hil.returncode == 2 and "registers no hardware bridge" in hil.stderr
    source = loop.read_text().replace("[shared]\n", '[shared]\npreset = "mars"\n')
    preset = tmp_path / "preset.toml"
    preset.write_text(source)
    refused = engine("run", preset, "--out", tmp_path / "p")
    assert refused.returncode == 2 and "preset = 'mars': unknown" in refused.stderr
    by_name = engine("run", "gain_chain", "--out", tmp_path / "n")
    assert by_name.returncode == 2 and "no scenario of that name" in by_name.stderr
    listed = engine("scenarios")
    assert listed.returncode == 0 and "no built scenarios" in listed.stdout
    for command in ("build", "hil-bench", "validate-model", "robot-emulator"):
        assert engine(command).returncode == 2  # not the engine's


def test_engine_campaign_on_mock_fmus(loop, tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(f'name = "gains"\nscenario = "{loop}"\nruns = 3\nseed = 1\n[parameters]\n'
                    '"gain" = { distribution = "sequence", values = [1.0, 2.0, 4.0] }\n')
    ran = engine("campaign", spec, "--out", tmp_path / "c", "--workers", "1", "--quiet")
    assert ran.returncode == 0, ran.stderr
    assert "3 of 3 runs" in ran.stdout and "0 failed" in ran.stdout
    assert (tmp_path / "c" / "summary.png").exists()


def test_a_shared_value_reaches_every_bound_parameter_in_libcosim(loop, tmp_path):
    """The .ssp carries the shared value in each bound component's ParameterBindings, which libcosim reads."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver

    archive = tmp_path / "loop.ssp"
    assert engine("pack", loop, "--out", archive).returncode == 0
    execution = CosimExecution.from_ssp_file(str(archive), step_size=int(0.1e9))
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    index = {i.name.decode(): i.index for i in execution.slave_infos()}
    refs = {name: {v.name.decode(): v.reference for v in execution.slave_variables(index[name])} for name in index}
    for _ in range(5):
        assert execution.step()
    ramp = observer.last_real_values(index["ramp"], [refs["ramp"]["y"]])[0]
    g1, g2 = (observer.last_real_values(index[g], [refs[g]["k"]])[0] for g in ("g1", "g2"))
    assert ramp > 0 and g1 == g2 == 2.0


def test_shared_declarations_are_checked(tmp_path, mock_fmus):
    from orchestrator.errors import ScenarioError
    from orchestrator.toml_scenario import load_toml_scenario

    cases = {
        'components = ["g2"]\nparameters = { "g1.k" = 2.0 }': "starts with the component name 'g1'",
        'parameters = { gain = { value = 2.0, bind = ["g9.k"] } }': "there is no component 'g9'",
        'parameters = { gain = 2.0 }': "bound to nothing",
        'colour = 1': "shared.colour: unknown key",
    }
    for declaration, expected in cases.items():
        path = tmp_path / "s.toml"
        path.write_text(LOOP.replace("MOCKS", str(mock_fmus["Gain"].parent))
                        .replace('parameters = { gain = { value = 2.0, bind = ["g1.k", "g2.k"] } }', declaration))
        with pytest.raises(ScenarioError, match=re.escape(expected)):
            load_toml_scenario(path)
    twice = tmp_path / "twice.toml"
    twice.write_text(LOOP.replace("MOCKS", str(mock_fmus["Gain"].parent)).replace(
        '[components.g2]\nfmu = "Gain.fmu"', '[components.g2]\nfmu = "Gain.fmu"\nparameters = { k = 2.0 }'))
    with pytest.raises(ScenarioError, match="both set g2.k: write it once"):
        load_toml_scenario(twice)
