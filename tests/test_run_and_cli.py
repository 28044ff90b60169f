"""`cosim run` and the other commands: results written as the run goes, failures, interruptions,
and user errors reported in one line with exit code 2."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from balloon_app.cli import main
from orchestrator.interrupts import InterruptFlag, Interrupted
from orchestrator.results import read_results
from orchestrator.run import RunOptions, run


def write_toml(path: Path, mock_fmus, body: str) -> Path:
    path.write_text(body.replace("MOCKS", str(mock_fmus["Ramp"].parent)))
    return path



SIMPLE = """
name = "simple"
base_step = 0.05
stop_time = 1.0
fmu_dir = "MOCKS"
connections = ["ramp.y -> c.u"]

[components.ramp]
fmu = "Ramp.fmu"
parameters = { slope = 2.0 }

[components.c]
fmu = "Counter.fmu"
"""

FAILING = """
name = "failing"
base_step = 0.05
stop_time = 2.0
fmu_dir = "MOCKS"

[components.ramp]
fmu = "Ramp.fmu"

[components.bad]
fmu = "Failing.fmu"
parameters = { fail_at = 0.5 }
"""


def test_run_writes_results_and_metadata(tmp_path, mock_fmus):
    source = write_toml(tmp_path / "simple.toml", mock_fmus, SIMPLE)
    result = run(source, RunOptions(out=tmp_path / "out"))
    assert result.status == "completed" and result.stopped_at == 1.0
    data = read_results(tmp_path / "out")
    assert list(data)[0] == "time" and "ramp.y" in data and "c.last_u" in data
    assert len(data["time"]) == 21 and data["time"][-1] == 1.0
    assert np.allclose(data["ramp.y"], 2.0 * data["time"])
    meta = json.loads((tmp_path / "out" / "metadata.json").read_text())
    assert meta["status"] == "completed" and meta["base_step"] == 0.05
    assert meta["component_steps"] == {"ramp": 0.05, "c": 0.05}
    assert len(meta["scenario_sha256"]) == 64 and meta["real_time_factor"] > 0
    assert meta["units"]["ramp.y"] is None and meta["versions"]["fmpy"]


def test_failed_run_keeps_the_completed_steps_and_names_component_and_time(tmp_path, mock_fmus, capsys):
    source = write_toml(tmp_path / "failing.toml", mock_fmus, FAILING)
    code = main(["run", str(source), "--out", str(tmp_path / "out"), "--quiet"])
    assert code == 1
    err = capsys.readouterr().err
    assert "bad: fmi2DoStep returned discard: mock failure: cannot step past 0.5 s (at t = 0.5 s)" in err
    data = read_results(tmp_path / "out")
    assert data["time"][-1] == 0.5 and len(data["time"]) == 11
    meta = json.loads((tmp_path / "out" / "metadata.json").read_text())
    assert meta["status"] == "failed" and meta["stopped_at"] == 0.5 and "bad" in meta["error"]


def test_interrupted_run_keeps_its_rows_and_says_where_it_stopped(tmp_path, mock_fmus):
    source = write_toml(tmp_path / "simple.toml", mock_fmus, SIMPLE)

    flag = InterruptFlag()

    def interrupt(t, t_end, rtf):
        if t >= 0.3:
            flag.signum = signal.SIGINT  # what the handler does when the signal arrives

    with pytest.raises(Interrupted) as stop:
        run(source, RunOptions(out=tmp_path / "out", progress=interrupt, interrupt=flag))
    assert stop.value.exit_code == 130 and "at t = 0.3 s" in str(stop.value)
    meta = json.loads((tmp_path / "out" / "metadata.json").read_text())
    assert meta["status"] == "interrupted" and meta["stopped_at"] == pytest.approx(0.3)
    data = read_results(tmp_path / "out")
    assert data["time"][-1] == pytest.approx(0.3)


def test_record_option_selects_columns(tmp_path, mock_fmus):
    source = write_toml(tmp_path / "simple.toml", mock_fmus, SIMPLE)
    code = main(["run", str(source), "--out", str(tmp_path / "out"), "--record", "ramp.y", "c.*", "--quiet",
                 "--record-every", "2"])
    assert code == 0
    data = read_results(tmp_path / "out")
    assert list(data) == ["time", "ramp.y", "c.steps", "c.last_u", "c.t_end", "c.step_size"]
    assert len(data["time"]) == 11


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda d, m: d / "missing.toml", "missing.toml: cannot be read"),
        (lambda d, m: _write(d / "bad.ssd", "<ssd:SystemStructureDescription"), "malformed XML"),
        (lambda d, m: _write(d / "bad.toml", "name = [unclosed"), "malformed TOML"),
        (lambda d, m: write_toml(d / "v.toml", m, SIMPLE.replace("ramp.y -> c.u", "ramp.speed -> c.u")),
         "component 'ramp' has no variable 'speed'"),
        (lambda d, m: write_toml(d / "p.toml", m, SIMPLE.replace("slope = 2.0", 'slope = "steep"')),
         "parameter ramp.slope = 'steep': not a valid Real value"),
        (lambda d, m: write_toml(d / "s.toml", m, SIMPLE.replace("base_step = 0.05", "base_step = -1")),
         "base step"),
        (lambda d, m: write_toml(d / "f.toml", m, SIMPLE.replace("Counter.fmu", "Nope.fmu")), "FMU file(s) not found"),
    ],
)
def test_user_errors_give_one_clear_line_and_exit_code_2(tmp_path, mock_fmus, make, message):
    path = make(tmp_path, mock_fmus)
    completed = subprocess.run([sys.executable, "-m", "balloon_app", "run", str(path), "--out", str(tmp_path / "o")],
                               capture_output=True, text=True, timeout=120)
    assert completed.returncode == 2, completed.stderr
    assert message in completed.stderr
    assert "Traceback" not in completed.stderr


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def test_bad_event_file_is_refused(tmp_path, mock_fmus):
    source = write_toml(tmp_path / "simple.toml", mock_fmus, SIMPLE)
    events = _write(tmp_path / "e.yaml",
                    "events:\n  - time: 0.2\n    model: c\n    variable: u\n    action: shake\n    value: 1\n")
    assert main(["validate", str(source), "--events", str(events)]) == 2
    events = _write(tmp_path / "e2.yaml",
                    "events:\n  - time: 0.2\n    model: c\n    variable: steps\n    value: 1\n    action: override\n")
    assert main(["validate", str(source), "--events", str(events)]) == 2


def test_validate_and_info_commands(tmp_path, mock_fmus, capsys):
    source = write_toml(tmp_path / "simple.toml", mock_fmus, SIMPLE)
    assert main(["validate", str(source)]) == 0
    assert "valid (2 components, 1 connections)" in capsys.readouterr().out
    assert main(["info", str(source), "--variables"]) == 0
    out = capsys.readouterr().out
    assert "ramp: Ramp.fmu" in out and "ramp.y -> c.u" in out and "parameter" in out


def test_set_overrides_a_parameter_for_one_run(tmp_path, mock_fmus):
    source = write_toml(tmp_path / "simple.toml", mock_fmus, SIMPLE)
    assert main(["run", str(source), "--out", str(tmp_path / "out"), "--quiet", "--set", "ramp.slope=5"]) == 0
    data = read_results(tmp_path / "out")
    assert data["ramp.y"][-1] == pytest.approx(5.0)
    assert main(["run", str(source), "--out", str(tmp_path / "o2"), "--quiet", "--set", "nobody.slope=5"]) == 2


def test_plot_draws_the_figures_of_a_run(tmp_path, built_fmus):
    from balloon_app.build import pack_source

    paper = Path(__file__).resolve().parent.parent / "balloon_app" / "scenarios" / "paper_closed_loop.toml"
    archive = pack_source(paper, built_fmus["BalloonPlant"].parent, tmp_path / "paper.ssp")
    assert main(["run", str(archive), "--out", str(tmp_path / "run"), "--stop-time", "2", "--quiet", "--plot"]) == 0
    for name in ("payload_position", "swing_rates", "ugv_accelerations", "tensions"):
        assert (tmp_path / "run" / f"{name}.png").stat().st_size > 10_000


def test_the_version_reader_gives_what_importlib_metadata_gives_for_every_installed_distribution():
    from importlib import metadata

    from orchestrator.versions import NOT_INSTALLED, installed_version

    names = {d.metadata["Name"] for d in metadata.distributions() if d.metadata["Name"]}
    assert len(names) > 20  # this environment's packages: fmpy, numpy, casadi, dask, ...
    for name in sorted(names):
        assert installed_version(name) == metadata.version(name), name
        assert installed_version(name.upper().replace("-", "_")) == metadata.version(name), name
    assert installed_version("no-such-distribution-here") == NOT_INSTALLED


#: Modules only other commands need (robot-check's wire protocol, animate, the live view's server) and
#: importlib.metadata (the email package): loading them made every `cosim run` start about 40 ms later.
NOT_FOR_A_RUN = ("balloon_app.robot_check", "balloon_app.animation", "balloon_app.live_page", "orchestrator.live",
                 "cosim.wire", "importlib.metadata", "email.message", "matplotlib")


def test_a_run_loads_none_of_the_modules_only_other_commands_need(tmp_path, mock_fmus):
    path = write_toml(tmp_path / "simple.toml", mock_fmus, SIMPLE)
    script = ("import sys\nfrom balloon_app.__main__ import main\n"
              f"sys.argv = ['cosim', 'run', {str(path)!r}, '--out', {str(tmp_path / 'o')!r}, '--quiet']\n"
              "code = main()\nprint('modules:', code, *sorted(sys.modules))\n")
    completed = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    _, code, *loaded = completed.stdout.splitlines()[-1].split()
    assert code == "0", completed.stderr
    assert "orchestrator.run" in loaded and "fmpy" in loaded  # the probe sees the run's own modules
    assert sorted(set(NOT_FOR_A_RUN) & set(loaded)) == []
    meta = json.loads((tmp_path / "o" / "metadata.json").read_text())
    assert meta["versions"]["balloon-cosim"] not in ("", "not installed") and meta["versions"]["fmpy"]


@pytest.mark.parametrize("command", ["run", "build", "robot-check", "animate", "campaign", "hil-bench"])
def test_each_commands_help_lists_its_options_when_only_that_command_is_configured(command, capsys):
    with pytest.raises(SystemExit) as done:
        main([command, "--help"])
    assert done.value.code == 0
    text = capsys.readouterr().out
    assert f"usage: cosim {command}" in text and text.count("--") >= 2, text


def test_the_commands_list_names_every_command(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    text = capsys.readouterr().out
    for command in ("run", "campaign", "build", "robot-check", "animate", "hil-bench", "validate-model"):
        assert command in text


def test_the_command_ends_with_its_code_after_every_exit_function_and_with_its_output_whole(tmp_path, mock_fmus):
    """orchestrator.process_exit: the process skips only the teardown of its modules; exit functions registered
    during the command (here a temporary folder's removal, as tempfile and multiprocessing register theirs) still
    run, the output is whole, and the exit code is the command's (0, then 2 for a user's error)."""
    path = write_toml(tmp_path / "simple.toml", mock_fmus, SIMPLE)
    scratch = tmp_path / "scratch"
    script = ("import atexit, shutil, sys\nfrom pathlib import Path\nimport balloon_app.cli as cli\n"
              "from balloon_app.__main__ import main\n"
              f"folder = Path({str(scratch)!r}); folder.mkdir()\n"
              "command = cli.main\n"
              "def registering(*args):  # an exit function registered during the command, as tempfile's are\n"
              "    atexit.register(shutil.rmtree, folder)\n"
              "    code = command(*args)\n"
              "    sys.stdout.write('x' * 100000)  # output still in its buffer when the command returns\n"
              "    return code\n"
              "cli.main = registering\n"
              "sys.argv = ['cosim', *sys.argv[1:]]\n"
              "raise SystemExit(main())\n")
    done = subprocess.run([sys.executable, "-c", script, "run", str(path), "--out", str(tmp_path / "o"), "--quiet"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.endswith("x" * 100000) and "completed" in done.stdout
    assert not scratch.exists()  # the exit function registered after the entry point's ran
    assert json.loads((tmp_path / "o" / "metadata.json").read_text())["status"] == "completed"
    scratch.mkdir()
    refused = subprocess.run([sys.executable, "-c", script.replace("folder.mkdir()", "pass"), "run",
                              str(tmp_path / "missing.toml"), "--out", str(tmp_path / "o2")],
                             capture_output=True, text=True, timeout=120)
    assert refused.returncode == 2 and "missing.toml: cannot be read" in refused.stderr
    assert refused.stdout.endswith("x" * 100000) and not scratch.exists()
