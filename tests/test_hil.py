"""Hardware in the loop: a Ugv component swapped for the emulated robot by one option, in real time."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from balloon_app.build import pack_source
from balloon_app.cli import main
from balloon_app.hil_bench import hil_bench, start_emulator
from orchestrator.results import read_results

from .support import build_folder, hil_bench_that_kept_time

PAPER = Path(__file__).resolve().parent.parent / "balloon_app" / "scenarios" / "paper_closed_loop.toml"


@pytest.fixture(scope="module")
def paper_archive(built_fmus, tmp_path_factory):
    return pack_source(PAPER, built_fmus["BalloonPlant"].parent, tmp_path_factory.mktemp("hil") / "paper.ssp")


@pytest.fixture()
def bridge_found(built_fmus, tmp_path, monkeypatch):
    """UgvSerialBridge.fmu is looked up in the build folder's fmus/: the session's."""
    monkeypatch.setenv("COSIM_BUILD_DIR", str(build_folder(built_fmus, tmp_path)))


def test_hil_bench_runs_the_paper_scenario_with_ugv2_on_the_emulator(paper_archive, tmp_path, bridge_found):
    results = hil_bench_that_kept_time(lambda k: hil_bench(paper_archive, tmp_path / f"bench{k}", stop_time=3.0))
    assert results["steps"] == 60 and results["real_time_factor_target"] == 1.0
    assert results["payload_difference_max_m"] < 0.02
    bench = max(tmp_path.glob("bench*"), key=lambda f: f.name)  # the attempt returned is the last one written
    meta = json.loads((bench / "hil" / "metadata.json").read_text())
    recorded = read_results(bench / "hil")["ugv2.link.round_trip"]
    assert results["round_trip_max_s"] == pytest.approx(recorded[1:].max(), rel=1e-6) and recorded[1:].min() > 0
    assert meta["hil"] == {"ugv2": results["port"]} and meta["fmus"]["ugv2"]["file"].endswith("UgvSerialBridge.fmu")


def test_lost_link_stops_the_run_naming_robot_port_and_time(paper_archive, tmp_path, bridge_found, capsys):
    emulator, port = start_emulator(10.0, ["--stop-after", "1.5"])
    try:
        code = main(["run", str(paper_archive), "--out", str(tmp_path / "run"), "--hil", f"ugv2={port}",
                     "--stop-time", "5", "--quiet"])
    finally:
        emulator.terminate()
        emulator.wait(timeout=10)
    assert code == 1
    err = capsys.readouterr().err
    assert f"ugv2: fmi2DoStep returned discard: robot on {port}: no feedback within 0.1 s at t = " in err
    data = read_results(tmp_path / "run")
    assert 1.0 < data["time"][-1] < 2.5  # stopped about 1.5 s after the first command; steps so far kept
    meta = json.loads((tmp_path / "run" / "metadata.json").read_text())
    assert meta["status"] == "failed"


@pytest.mark.parametrize("option, message", [("ugv9=/dev/null", "no component 'ugv9'"), ("ugv2", "must read COMPONENT=PORT")])
def test_bad_hil_options_are_user_errors(paper_archive, tmp_path, option, message, capsys):
    assert main(["run", str(paper_archive), "--out", str(tmp_path / "o"), "--hil", option, "--quiet"]) == 2
    assert message in capsys.readouterr().err
