"""Ctrl-C and SIGTERM at any moment: exit 130 / 143, metadata.json marked interrupted, no crash.

The runs are real subprocesses started with SIGINT at its default disposition
(a background job of a non-interactive shell would ignore it), signalled at
random moments from start-up to the end of the run.
"""

from __future__ import annotations

import json
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from balloon_app.library import SYNTHETIC_LOGS

from orchestrator.interrupts import exit_code

from .support import build_folder, wait_for_handlers

COSIM = [sys.executable, "-m", "balloon_app"]
SYNTHETIC_LOG = SYNTHETIC_LOGS / "case2_slip_drag0.6.csv"


def _default_signals() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def interrupted(command: list[str], delay: float, signum: int = signal.SIGINT,
                cwd: Path | None = None, after_handlers: bool = False) -> subprocess.CompletedProcess:
    """Run ``command`` (in ``cwd``), send ``signum`` after ``delay`` seconds, wait for its end.

    ``after_handlers``: the delay counts from when the program has installed its SIGTERM handler (the entry
    point's first act, which the interpreter does not do by itself), not from the start: on a loaded machine
    the interpreter alone can take longer than the delay to start the program."""
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               preexec_fn=_default_signals, cwd=cwd)
    if after_handlers:
        wait_for_handlers(process, signal.SIGTERM)
    time.sleep(delay)
    process.send_signal(signum)
    out, err = process.communicate(timeout=120)
    return subprocess.CompletedProcess(command, process.returncode, out, err)


@pytest.fixture(scope="module")
def warm_paper(paper_ssp, tmp_path_factory):
    """The paper scenario once to its end, so the MPC's compiled functions are cached before the timed runs."""
    out = tmp_path_factory.mktemp("warm")
    done = subprocess.run([*COSIM, "run", str(paper_ssp), "--out", str(out), "--stop-time", "1", "--quiet"],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return paper_ssp


def _signalled_pair(ssp: Path, jobs: list[tuple[Path, float, int]]) -> list[tuple]:
    """Start the runs of ``jobs`` (out, delay, signal) together, signal each at its delay, collect the outcomes."""
    started = time.monotonic()
    processes = []
    for out, _delay, _signum in jobs:
        command = [*COSIM, "run", str(ssp), "--out", str(out), "--stop-time", "6", "--real-time", "2", "--quiet"]
        processes.append(subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                          preexec_fn=_default_signals))
    for process, (_out, delay, signum) in sorted(zip(processes, jobs), key=lambda pair: pair[1][1]):
        time.sleep(max(0.0, started + delay - time.monotonic()))
        process.send_signal(signum)
    outcomes = []
    for process, (out, delay, signum) in zip(processes, jobs):
        _, err = process.communicate(timeout=120)
        meta = out / "metadata.json"
        status = json.loads(meta.read_text())["status"] if meta.exists() else None
        outcomes.append((delay, signum, process.returncode, status, err))
    return outcomes


def test_signals_at_random_moments_always_exit_with_their_code_and_keep_metadata(warm_paper, tmp_path):
    """30 runs of the paper scenario (3 s of wall time each, paced; the start-up before them): 24 SIGINT, 6 SIGTERM,
    anywhere from start-up on (at most 2.6 s in: with every FMU native the start-up takes well under 0.4 s, so each
    signal falls within the run)."""
    rng = random.Random(20261215)
    jobs = [(tmp_path / f"run{k}", rng.uniform(0.3, 2.6), signal.SIGINT if k % 5 else signal.SIGTERM)
            for k in range(30)]
    outcomes = [o for k in range(0, len(jobs), 2) for o in _signalled_pair(warm_paper, jobs[k:k + 2])]
    for delay, signum, code, status, err in outcomes:
        where = f"signal {signal.Signals(signum).name} after {delay:.2f} s: exit {code}, stderr {err[-400:]!r}"
        assert code == exit_code(signum), where
        assert status == "interrupted", where
        assert "Traceback" not in err and "Fatal" not in err, where
        assert err.strip().splitlines()[-1].startswith(f"cosim run: interrupted by {signal.Signals(signum).name} at t = ")
    assert sum(signum == signal.SIGINT for _, signum, *_ in outcomes) == 24


def test_an_interrupted_run_keeps_its_rows(warm_paper, tmp_path):
    done = interrupted([*COSIM, "run", str(warm_paper), "--out", str(tmp_path / "o"), "--stop-time", "6",
                        "--real-time", "1", "--quiet"], delay=3.5)
    assert done.returncode == 130, done.stderr
    meta = json.loads((tmp_path / "o" / "metadata.json").read_text())
    rows = (tmp_path / "o" / "results.csv").read_text().strip().splitlines()
    assert meta["status"] == "interrupted" and meta["rows_written"] == len(rows) - 1 > 10
    assert f"at t = {meta['stopped_at']:g} s" in done.stderr


def test_hil_bench_interrupted_stops_the_emulator_and_says_so(warm_paper, built_fmus, tmp_path, monkeypatch):
    out = tmp_path / "bench"
    monkeypatch.setenv("COSIM_BUILD_DIR", str(build_folder(built_fmus, tmp_path)))  # where --hil finds the bridge
    done = interrupted([*COSIM, "hil-bench", "--scenario", str(warm_paper), "--out", str(out), "--stop-time", "6"],
                       delay=3.0, cwd=tmp_path)
    assert done.returncode == 130, done.stderr
    assert json.loads((out / "metadata.json").read_text())["status"] == "interrupted"
    assert json.loads((out / "hil" / "metadata.json").read_text())["status"] == "interrupted"
    assert "Traceback" not in done.stderr


def signalled_when(command: list[str], ready: Path, signum: int = signal.SIGINT, timeout: float = 120.0):
    """Run ``command``; once the file ``ready`` exists (the command is under way), send ``signum``."""
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               preexec_fn=_default_signals)
    deadline = time.monotonic() + timeout
    while not ready.exists() and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    process.send_signal(signum)
    _, err = process.communicate(timeout=120)
    return subprocess.CompletedProcess(command, process.returncode, "", err)


def test_validate_model_interrupted_writes_its_metadata(built_fmus, tmp_path):
    """Signalled once the nominal replay is written, while the fit replays the log again and again."""
    out = tmp_path / "validation"
    done = signalled_when([*COSIM, "validate-model", str(SYNTHETIC_LOG), "--out", str(out), "--fmu-dir",
                           str(built_fmus["BalloonPlant"].parent), "--fit", "balloon.drag_coefficient",
                           "--fit", "payload.mass"], ready=out / "replay" / "results" / "metadata.json")
    assert done.returncode == 130, done.stderr
    assert json.loads((out / "metadata.json").read_text())["status"] == "interrupted"
    assert "Traceback" not in done.stderr


def test_campaign_interrupted_keeps_finished_runs_and_resumes(mock_fmus, tmp_path):
    from .test_campaign import SCENARIO, SPEC
    from .test_run_and_cli import write_toml

    write_toml(tmp_path / "scenario.toml", mock_fmus, SCENARIO.replace("stop_time = 1.0", "stop_time = 5.0"))
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC.replace("runs = 4", "runs = 400"))
    out = tmp_path / "campaign"
    process = subprocess.Popen([*COSIM, "campaign", str(spec), "--out", str(out), "--workers", "2", "--quiet"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=_default_signals)
    deadline = time.monotonic() + 120
    while not list((out / "runs").glob("run-*.json")) and time.monotonic() < deadline:
        time.sleep(0.1)  # signalled once some runs have finished and others are under way
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=120)
    done = subprocess.CompletedProcess(process.args, process.returncode, "", err)
    assert done.returncode == 130, done.stderr
    meta = json.loads((out / "metadata.json").read_text())
    assert meta["status"] == "interrupted" and 0 < meta["finished"] < 400
    assert "run the same command again to resume" in done.stderr.strip().splitlines()[-1]
    assert (out / "campaign.parquet").exists()


@pytest.mark.parametrize("delay", [0.0, 0.05, 0.25])
def test_a_signal_while_the_libraries_load_is_taken_like_any_other(warm_paper, tmp_path, delay):
    """The entry point (balloon_app.__main__) catches signals before it imports numpy and fmpy: a signal ``delay``
    after that (the imports take a few tenths of a second; the run, paced, 2 s after them) ends the run like any
    other."""
    out = tmp_path / "o"
    done = interrupted([*COSIM, "run", str(warm_paper), "--out", str(out), "--stop-time", "4", "--real-time", "2",
                        "--quiet"], delay=delay, after_handlers=True)
    assert done.returncode == 130, done.stderr[-1500:]
    assert "Traceback" not in done.stderr and "KeyboardInterrupt" not in done.stderr
    assert json.loads((out / "metadata.json").read_text())["status"] == "interrupted"


def test_a_signal_after_the_commands_last_look_still_ends_it_with_the_signals_code(tmp_path, monkeypatch, mock_fmus):
    """A signal that arrives once the run has done its last step (its flag set after the run's last check, as a
    Ctrl-C during the judging or the writing of metadata.json) ends the command with 130, not 0: the run's
    record stays whole and completed, and the message says the signal came after the work."""
    import orchestrator.cli as cli
    import orchestrator.run as engine_run
    from orchestrator.interrupts import InterruptFlag

    from .test_engine import LOOP

    flag = InterruptFlag()
    real_run = engine_run.run  # (cmd_run imports it when it runs)

    def run_then_signal(*args, **kwargs):
        result = real_run(*args, **kwargs)
        flag.signum = signal.SIGINT  # what the handler does, after the run's last look at the flag
        return result

    monkeypatch.setattr(engine_run, "run", run_then_signal)
    scenario = tmp_path / "loop.toml"
    scenario.write_text(LOOP.replace("MOCKS", str(mock_fmus["Gain"].parent)))
    code = cli.main(["run", str(scenario), "--out", str(tmp_path / "out"), "--quiet"], interrupt=flag)
    assert code == 130
    assert json.loads((tmp_path / "out" / "metadata.json").read_text())["status"] == "completed"
