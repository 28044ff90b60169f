"""Every user error is one clear line and exit 2; nothing mixes with an earlier run; nothing is left in TMPDIR."""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from balloon_app.library import SYNTHETIC_LOGS

from balloon_app.cli import main

from .test_campaign import SCENARIO, SPEC
from .test_run_and_cli import SIMPLE, write_toml

COSIM = [sys.executable, "-m", "balloon_app"]
SYNTHETIC_LOG = SYNTHETIC_LOGS / "case2_slip_drag0.6.csv"


@pytest.fixture
def simple(tmp_path, mock_fmus) -> Path:
    return write_toml(tmp_path / "simple.toml", mock_fmus, SIMPLE)


def one_line_error(capsys, code: int, expected: str, returned: int = 2) -> str:
    err = capsys.readouterr().err.strip()
    assert code == returned, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert expected in err, err
    return err


# -- output folders ------------------------------------------------------------------------
def test_a_folder_holding_an_earlier_run_is_refused_unless_overwrite(simple, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", str(simple), "--out", str(out), "--quiet"]) == 0
    (out / "payload_position.png").write_bytes(b"an earlier figure")
    code = main(["run", str(simple), "--out", str(out), "--quiet"])
    one_line_error(capsys, code, f"--out {out} holds an earlier run (metadata.json, payload_position.png, results.csv)")
    assert main(["run", str(simple), "--out", str(out), "--quiet", "--overwrite"]) == 0
    assert not (out / "payload_position.png").exists()


def test_a_failed_run_leaves_only_its_own_files(simple, tmp_path, mock_fmus, capsys):
    out = tmp_path / "out"
    assert main(["run", str(simple), "--out", str(out), "--quiet"]) == 0
    bad = write_toml(tmp_path / "bad.toml", mock_fmus, SIMPLE.replace("slope = 2.0", "slope = 2.0, missing = 1.0"))
    assert main(["run", str(bad), "--out", str(out), "--quiet", "--overwrite"]) == 2  # refused before anything runs
    assert (out / "results.csv").exists()  # nothing was removed for a run that never started
    failing = write_toml(tmp_path / "failing.toml", mock_fmus, SIMPLE + '[components.bad]\nfmu = "Failing.fmu"\n'
                         'parameters = { fail_at = 0.0 }\n')
    assert main(["run", str(failing), "--out", str(out), "--quiet", "--overwrite"]) == 1
    meta = json.loads((out / "metadata.json").read_text())
    assert meta["status"] == "failed" and meta["scenario"] == str(failing.resolve())
    rows = (out / "results.csv").read_text().splitlines()
    assert len(rows) == 2 and "bad." in rows[0]  # its own header (with the failing component) and the t = 0 row
    assert rows[1].startswith("0.0,")
    err = capsys.readouterr().err
    assert "results up to t = 0 s" in err


@pytest.mark.parametrize("command", ["run", "plot", "validate-model", "campaign", "build"])
def test_an_output_path_that_is_a_file_is_one_line(command, simple, tmp_path, capsys, built_fmus, mock_fmus):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    results = tmp_path / "results"
    assert main(["run", str(simple), "--out", str(results), "--quiet"]) == 0
    capsys.readouterr()
    spec = tmp_path / "spec.toml"
    write_toml(tmp_path / "scenario.toml", mock_fmus, SCENARIO)
    spec.write_text(SPEC)
    argv = {
        "run": ["run", str(simple), "--out", str(blocker), "--quiet"],
        "plot": ["plot", str(results), "--out", str(blocker)],
        "validate-model": ["validate-model", str(SYNTHETIC_LOG), "--out", str(blocker),
                           "--fmu-dir", str(built_fmus["BalloonPlant"].parent)],
        "campaign": ["campaign", str(spec), "--out", str(blocker), "--quiet"],
        "build": ["build", "--out", str(blocker)],
    }[command]
    one_line_error(capsys, main(argv), f"{blocker}: is a file, not a folder")


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_a_read_only_output_folder_is_one_line(simple, tmp_path, capsys):
    folder = tmp_path / "locked"
    folder.mkdir()
    folder.chmod(stat.S_IRUSR | stat.S_IXUSR)
    try:
        one_line_error(capsys, main(["run", str(simple), "--out", str(folder), "--quiet"]), "is not writable")
    finally:
        folder.chmod(stat.S_IRWXU)


def test_an_output_folder_that_cannot_be_created_is_one_line(simple, capsys):
    """/proc refuses new folders even to root."""
    one_line_error(capsys, main(["run", str(simple), "--out", "/proc/cosim-out", "--quiet"]),
                   "--out /proc/cosim-out: cannot be created: No such file or directory")


def test_the_emulator_truth_log_in_a_missing_folder_is_one_line(tmp_path):
    done = subprocess.run([*COSIM, "robot-emulator", "--duration", "0.1", "--truth-log", str(tmp_path / "no" / "t.csv")],
                          capture_output=True, text=True, timeout=60, check=False)
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [f"cosim robot-emulator: error: --truth-log {tmp_path / 'no' / 't.csv'}: "
                                                "cannot be written: No such file or directory"]


# -- bad files and values ------------------------------------------------------------------
def test_plot_of_a_folder_without_results_and_of_a_file_that_is_no_results_file(tmp_path, capsys):
    one_line_error(capsys, main(["plot", str(tmp_path)]), "no results.csv")
    (tmp_path / "results.csv").write_text("name,age\nada,36\n")
    one_line_error(capsys, main(["plot", str(tmp_path)]), "not a results file of `cosim run`")
    one_line_error(capsys, main(["plot", str(tmp_path / "results.csv")]), "not a folder")


def test_bad_yaml_in_an_events_file_is_one_line_with_line_and_column(simple, tmp_path, capsys):
    events = tmp_path / "events.yaml"
    events.write_text("events:\n  - time: 1.0\n    value: [1, 2\n")
    code = main(["run", str(simple), "--out", str(tmp_path / "o"), "--events", str(events), "--quiet"])
    one_line_error(capsys, code, f"event file {events}: malformed YAML at line 4, column 1")


def test_a_log_with_a_nan_cell_names_the_row_and_the_column(tmp_path, built_fmus, capsys):
    lines = SYNTHETIC_LOG.read_text().splitlines()
    header = next(k for k, line in enumerate(lines) if not line.startswith("#"))
    cells = lines[header + 3].split(",")
    cells[2] = "nan"
    lines[header + 3] = ",".join(cells)
    log = tmp_path / "nan.csv"
    log.write_text("\n".join(lines) + "\n")
    column = lines[header].split(",")[2]
    code = main(["validate-model", str(log), "--out", str(tmp_path / "v"), "--fmu-dir",
                 str(built_fmus["BalloonPlant"].parent)])
    err = one_line_error(capsys, code, f"data row 4: {column} = nan is not a finite number")
    assert len(err) < 300


@pytest.mark.parametrize("options, expected", [
    (["--stop-time", "-1"], "stop time -1 s: must be after the start time 0 s"),
    (["--stop-time", "0"], "stop time 0 s: must be after the start time 0 s"),
    (["--record-every", "0"], "--record-every 0: must be an integer >= 1"),
    (["--real-time", "0"], "--real-time 0.0: must be a finite factor > 0"),
    (["--real-time", "-2"], "--real-time -2.0: must be a finite factor > 0"),
    (["--hil", "c=/dev/null"], "--hil c=...: c runs Counter.fmu, which UgvSerialBridge.fmu cannot stand in for"),
])
def test_run_options_out_of_range_exit_2(options, expected, simple, tmp_path, capsys):
    one_line_error(capsys, main(["run", str(simple), "--out", str(tmp_path / "o"), "--quiet", *options]), expected)
    assert not (tmp_path / "o" / "metadata.json").exists()


def test_missing_components_are_one_line_each_not_one_per_connection(tmp_path, mock_fmus, capsys):
    body = SIMPLE.replace('connections = ["ramp.y -> c.u"]',
                          'connections = ["ramp.y -> c.u", "ghost.a -> c.u2", "ghost.b -> c.u3", "ramp.y -> ghost.c"]')
    scenario = write_toml(tmp_path / "ghost.toml", mock_fmus, body)
    main(["validate", str(scenario)])
    err = capsys.readouterr().err
    assert "scenario has no component 'ghost'; 3 connection(s) name it" in err
    assert err.count("component 'ghost'") == 1 and len(err.strip().splitlines()) == 1


def test_a_broken_archive_is_named_not_its_unpacked_description(tmp_path, capsys):
    import zipfile

    archive = tmp_path / "broken.ssp"
    with zipfile.ZipFile(archive, "w") as zipped:
        zipped.writestr("SystemStructure.ssd", "<ssd:SystemStructureDescription")
    err = one_line_error(capsys, main(["validate", str(archive)]), f"{archive}: malformed XML in SystemStructure.ssd")
    assert "cache" not in err


def test_validate_model_refuses_a_folder_holding_an_earlier_validation(tmp_path, built_fmus, capsys):
    out = tmp_path / "v"
    argv = ["validate-model", str(SYNTHETIC_LOG), "--out", str(out), "--fmu-dir", str(built_fmus["BalloonPlant"].parent)]
    assert main(argv) == 0
    assert json.loads((out / "metadata.json").read_text())["status"] == "completed"
    capsys.readouterr()
    one_line_error(capsys, main(argv), f"--out {out} holds an earlier run (metadata.json, replay, validation.json")
    assert main([*argv, "--overwrite"]) == 0


# -- validate catches what run refuses before time 0 ---------------------------------------
@pytest.mark.parametrize("options, expected", [
    (["--set", "ramp.nothing=1"], "component 'ramp' has no variable 'nothing'"),
    (["--set", "ghost.slope=1"], "--set ghost.slope: must be 'component.parameter' with a component of"),
    (["--stop-time", "0"], "stop time 0 s: must be after the start time 0 s"),
])
def test_validate_takes_the_options_of_run(options, expected, simple, capsys):
    code = main(["validate", str(simple), *options])
    assert code == 2 and expected in capsys.readouterr().err


@pytest.mark.parametrize("event, expected", [
    ("{ time: 0.5, model: ramp, variable: slope, action: override, value: 1.0 }", "is a parameter; only inputs"),
    ("{ time: 0.5, model: c, variable: u, action: override, value: fast }", "c.u override value 'fast': not a Real"),
    ("{ time: -1.0, model: c, variable: u, action: override, value: 1.0 }", "event at -1 s (c.u): outside the run"),
    ("{ time: 5.0, model: c, variable: u, action: override, value: 1.0 }", "event at 5 s (c.u): outside the run"),
    ("{ time: 0.5, model: nobody, variable: u, action: override, value: 1.0 }", "unknown model 'nobody'"),
])
def test_validate_checks_events_like_run(event, expected, simple, tmp_path, capsys):
    events = tmp_path / "events.yaml"
    events.write_text(f"events:\n  - {event}\n")
    assert main(["validate", str(simple), "--events", str(events)]) == 2
    assert expected in capsys.readouterr().err
    assert main(["run", str(simple), "--out", str(tmp_path / "o"), "--events", str(events), "--quiet"]) == 2
    assert expected in capsys.readouterr().err


def test_validate_refuses_values_outside_the_declared_range_and_what_the_fmu_refuses(paper_ssp, capsys):
    code = main(["validate", str(paper_ssp), "--no-init", "--set", "plant.balloon.mass=-1"])
    assert code == 2
    assert "parameter plant.balloon.mass = -1 kg: outside the FMU's declared range [0, inf]" in capsys.readouterr().err
    code = main(["validate", str(paper_ssp), "--set", "plant.balloon.mass=0"])  # in range, but the FMU needs > 0
    err = capsys.readouterr().err
    assert code == 2 and "refused at initialisation, before time 0" in err
    assert "balloon.mass = 0.0: must be a finite number > 0" in err
    code = main(["validate", str(paper_ssp), "--set", "plant.payload.mass=3"])  # no equilibrium: what run would refuse
    err = capsys.readouterr().err
    assert code == 2 and "is not less than the balloon's net lift" in err


# -- nothing left in the temporary folder --------------------------------------------------
def test_commands_leave_nothing_in_the_temporary_folder(paper_ssp, tmp_path, mock_fmus):
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    write_toml(tmp_path / "scenario.toml", mock_fmus, SCENARIO)
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    env = {**os.environ, "TMPDIR": str(scratch)}
    commands = [
        ["run", str(paper_ssp), "--out", str(tmp_path / "run"), "--stop-time", "1", "--quiet"],
        ["validate", str(paper_ssp)],
        ["info", str(paper_ssp)],
        ["campaign", str(spec), "--out", str(tmp_path / "campaign"), "--workers", "1", "--quiet"],
    ]
    for argv in commands:
        done = subprocess.run([*COSIM, *argv], capture_output=True, text=True, timeout=600, env=env, check=False)
        assert done.returncode in (0, 1), done.stderr[-2000:]  # the campaign has a failing run by design
        assert sorted(p.name for p in scratch.iterdir()) == [], argv[0]
    meta = json.loads((tmp_path / "run" / "metadata.json").read_text())
    assert meta["scenario"] == str(paper_ssp.resolve())
    assert all(f["file"].startswith(f"{paper_ssp.resolve()}!/resources/") for f in meta["fmus"].values())
