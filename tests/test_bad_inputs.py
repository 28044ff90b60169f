"""The bad-input list: every command given what a careless user gives it. Each case must end with its
documented exit code (2: the user's error, before anything runs) and one clear line on stderr naming the
thing, the value and what is allowed; never a traceback, never a silent success.

A case is (id, command line, exit code, text the one line must hold). Placeholders: {paper} the paper's
scenario (.ssp), {simple} a small mock-FMU scenario, {results} a results folder of a 1 s run, {cut} and
{corrupted} copies of it whose results.csv was cut mid-row or had rows of another run's width written into
it, {spec} a campaign spec, {late_spec} one whose settle_time is after its runs' stop time, {log} a
synthetic log, {fmu_dir} the session's FMUs, {tmp} this test's folder, {file} a plain file. Nothing may
depend on a build folder of the checkout (a clean clone has none).
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import time

import pytest

from balloon_app.cli import main
from balloon_app.library import SYNTHETIC_LOGS

from .test_campaign import SCENARIO as CAMPAIGN_SCENARIO
from .test_campaign import SPEC as CAMPAIGN_SPEC
from .test_run_and_cli import SIMPLE, write_toml

RUN = "run {paper} --out {tmp}/o --stop-time 0.5 --quiet"
CASES = [
    # parameter values an FMU refuses, string choices included: named, before time 0
    ("controller kind", RUN + " --set mpc.controller.kind=foo", 2, "controller.kind = 'foo': allowed: ltv, nmpc, baseline"),
    ("tether model", RUN + " --set plant.tether.model=bungee", 2, "tether.model = 'bungee': allowed: rigid, elastic"),
    ("waypoints", RUN + " --set mpc.reference.waypoints=garbage", 2, "reference.waypoints row 1 = 'garbage'"),
    ("horizon", RUN + " --set mpc.mpc.horizon=-3", 2, "mpc.horizon = -3: must be an integer >= 1"),
    ("drive", RUN + " --set ugv1.drive=tracks", 2, "ugv1: drive = 'tracks': allowed: kinematic, wheels"),
    ("compute time", RUN + " --set mpc.timing.compute_time=sometimes", 2, "timing.compute_time"),
    ("stall response", RUN + " --set mpc.mpc.stall_response=panic", 2, "stall_response"),
    ("qp solver", RUN + " --set mpc.mpc.qp_solver=magic", 2, "qp_solver"),
    ("negative mass", RUN + " --set plant.balloon.mass=-1", 2, "outside the FMU's declared range"),
    ("zero mass", RUN + " --set plant.balloon.mass=0", 2, "balloon.mass = 0.0: must be a finite number > 0"),
    ("text for a number", RUN + " --set plant.balloon.mass=heavy", 2, "plant.balloon.mass"),
    ("unknown parameter", RUN + " --set plant.colour=red", 2, "colour"),
    ("unknown component", RUN + " --set crane.height=3", 2,
     "--set crane.height: must be 'component.parameter' with a component of"),
    ("an output set", RUN + " --set plant.payload.x=1", 2, "only parameters and inputs can be set"),
    ("assignment without =", RUN + " --set plant.balloon.mass", 2, "--set"),
    # steps, times, records
    ("base step not dividing the sample", RUN + " --base-step 0.033", 2, "must divide mpc.mpc.sample_time = 1 s"),
    ("base step zero", RUN + " --base-step 0", 2, "base step"),
    ("stop time negative", "run {paper} --out {tmp}/o --stop-time -1 --quiet", 2, "stop time"),
    ("stop time nan", "run {paper} --out {tmp}/o --stop-time nan --quiet", 2, "--stop-time nan s: must be a finite time"),
    ("record unknown", RUN + " --record plant.nope", 2, "recorded variable plant.nope: plant has no variable 'nope'"),
    ("record unknown component", RUN + " --record crane.x", 2, "unknown component 'crane'"),
    ("record every 0", RUN + " --record-every 0", 2, "--record-every 0: must be an integer >= 1"),
    ("real time 0", RUN + " --real-time 0", 2, "--real-time 0.0: must be a finite factor > 0"),
    ("hil without port", RUN + " --hil ugv2", 2, "--hil 'ugv2': must read COMPONENT=PORT"),
    ("hil unknown component", RUN + " --hil crane=/dev/null", 2, "crane"),
    ("events missing", RUN + " --events {tmp}/no_events.yaml", 2, "no_events.yaml"),
    # scenarios and folders
    ("no such scenario", "run no_such_scenario --out {tmp}/o --quiet", 2, "no_such_scenario"),
    ("a file that is not an archive", "run {file} --out {tmp}/o --quiet", 2, "plain.ssp"),
    ("out is a file", "run {simple} --out {file} --quiet", 2, "is a file, not a folder"),
    # validate: the same refusals without running
    ("validate controller kind", "validate {paper} --set mpc.controller.kind=foo", 2, "controller.kind = 'foo'"),
    ("validate drive", "validate {paper} --set ugv1.drive=tracks", 2, "ugv1: drive = 'tracks'"),
    ("validate base step", "validate {paper} --base-step 0.033", 2, "must divide mpc.mpc.sample_time"),
    ("validate horizon", "validate {paper} --set mpc.mpc.horizon=0", 2, "mpc.horizon = 0: must be an integer >= 1"),
    # readers
    ("plot a missing folder", "plot {tmp}/nothing", 2, "not a folder"),
    ("plot a cut file", "plot {cut}", 2, "cut mid-row after"),
    ("plot a corrupted file", "plot {corrupted}", 2, "corrupted"),
    ("report a cut file", "report {cut} --no-animation", 2, "cut mid-row after"),
    ("animate a corrupted file", "animate {corrupted} --gif", 2, "corrupted"),
    ("report into /proc", "report {results} --no-animation --out /proc/x.html", 2, "--out /proc/x.html: cannot be written"),
    ("animate into /proc", "animate {results} --gif --out /proc/x.gif", 2, "--out /proc/x.gif: cannot be written"),
    ("animate fps 0", "animate {results} --gif --fps 0", 2, "fps"),
    ("animate an MP4 into a folder", "animate {results} --out {tmp}", 2, "is a folder"),
    # campaigns
    ("campaign settle after stop", "campaign {late_spec} --out {tmp}/c --quiet", 2, "settle_time = 5 s: must be before"),
    ("campaign unknown scheme", "campaign {spec} --out {tmp}/c --quiet --scheduler foo://x:1", 2, "must be tcp://HOST:PORT"),
    ("campaign tls without credentials", "campaign {spec} --out {tmp}/c --quiet --scheduler tls://127.0.0.1:9", 2,
     "a TLS connection needs credentials"),
    ("campaign workers 0", "campaign {spec} --out {tmp}/c --quiet --workers 0", 2, "--workers 0: must be >= 1"),
    ("campaign run timeout", "campaign {spec} --out {tmp}/c --quiet --run-timeout -5", 2, "--run-timeout"),
    ("campaign missing spec", "campaign {tmp}/none.toml --out {tmp}/c --quiet", 2, "no such file"),
    # robots and benches
    ("robot-check baud 0", "robot-check /dev/null --baud 0", 2, "--baud 0: must be a whole number of bit/s"),
    ("robot-check pings 0", "robot-check /dev/null --pings 0", 2, "--pings must be >= 1"),
    ("hil-bench rate 0", "hil-bench --scenario {paper} --out {tmp}/h --rate 0", 2, "--rate 0.0: must be a finite number > 0 Hz"),
    ("hil-bench missing scenario", "hil-bench --scenario {tmp}/none.ssp --out {tmp}/h --stop-time 1", 2, "none.ssp"),
    ("validate-model unknown fit", "validate-model {log} --out {tmp}/v --fmu-dir {fmu_dir} --fit balloon.colour", 2,
     "--fit balloon.colour: not a Real parameter of BalloonPlant.fmu"),
    ("validate-model missing log", "validate-model {tmp}/none.csv --out {tmp}/v", 2, "none.csv"),
    ("pack into a zip", "pack {simple} --out {tmp}/x.zip", 2, "--out {tmp}/x.zip: must name an .ssp file"),
]


@pytest.fixture(scope="module")
def places(paper_ssp, built_fmus, mock_fmus, tmp_path_factory) -> dict[str, str]:
    """The placeholders' values (module docstring)."""
    from orchestrator.run import RunOptions, run

    root = tmp_path_factory.mktemp("bad_inputs")
    simple = write_toml(root / "simple.toml", mock_fmus, SIMPLE)
    results = root / "results"
    run(paper_ssp, RunOptions(out=results, stop_time=1.0))
    cut, corrupted = root / "cut", root / "corrupted"
    for copy in (cut, corrupted):
        shutil.copytree(results, copy)
    text = (results / "results.csv").read_text()
    (cut / "results.csv").write_text(text[: len(text) - len(text.splitlines()[-1]) // 2 - 1])
    lines = text.splitlines()
    lines[5] = lines[5] + "," + lines[5]  # a row twice as wide, as two writers make
    (corrupted / "results.csv").write_text("\n".join(lines) + "\n")
    write_toml(root / "scenario.toml", mock_fmus, CAMPAIGN_SCENARIO)
    (root / "spec.toml").write_text(CAMPAIGN_SPEC)
    (root / "late_spec.toml").write_text("stop_time = 1.0\nsettle_time = 5.0\n" + CAMPAIGN_SPEC)
    (root / "plain.ssp").write_text("not a zip archive")
    return {"paper": str(paper_ssp), "simple": str(simple), "results": str(results), "cut": str(cut),
            "corrupted": str(corrupted), "spec": str(root / "spec.toml"), "late_spec": str(root / "late_spec.toml"),
            "log": str(SYNTHETIC_LOGS / "case2_slip_drag0.6.csv"), "file": str(root / "plain.ssp"),
            "fmu_dir": str(built_fmus["BalloonPlant"].parent)}


def without_fmu_summary(lines: list[str]) -> list[str]:
    """stderr's lines less the summary of the FMUs' messages (a header line, then indented lines)."""
    kept, inside = [], False
    for line in lines:
        inside = line.startswith("FMU messages:") or (inside and line.startswith("  "))
        if not inside:
            kept.append(line)
    return kept


@pytest.mark.parametrize("command, code, expected", [case[1:] for case in CASES], ids=[case[0] for case in CASES])
def test_a_bad_input_is_one_line_with_its_exit_code(places, tmp_path, capsys, command, code, expected):
    values = {**places, "tmp": str(tmp_path)}
    argv = [part.format(**values) for part in command.split()]
    returned = main(argv)
    err = capsys.readouterr().err.strip()
    lines = without_fmu_summary(err.splitlines())
    assert returned == code, err
    assert len(lines) == 1 and "Traceback" not in err, err
    assert expected.format(**values) in lines[0], err


def test_a_results_file_that_is_cut_or_corrupted_is_never_drawn(places, tmp_path):
    """The readers check results.csv against itself and metadata.json: also a file cut at a row's end."""
    from orchestrator.errors import ScenarioError
    from orchestrator.results import read_results

    shortened = tmp_path / "shortened"
    shutil.copytree(places["results"], shortened)
    lines = (shortened / "results.csv").read_text().splitlines()
    (shortened / "results.csv").write_text("\n".join(lines[:-3]) + "\n")  # whole rows, but fewer than written
    with pytest.raises(ScenarioError, match="holds 18 rows, but metadata.json says the run wrote 21"):
        read_results(shortened)
    assert len(read_results(places["results"])["time"]) == 21


def test_validate_states_the_results_size_of_a_huge_run(places, capsys):
    code = main(["validate", places["simple"], "--stop-time", "1e9", "--no-init"])
    out = capsys.readouterr().out
    assert code == 0
    assert "warning: the run would write about" in out and "GB of results" in out and "--record-every" in out


def test_a_second_run_into_a_folder_in_use_is_refused_naming_the_holder(places, tmp_path, capsys):
    """With or without --overwrite: the first run, paced, holds the folder's lock; it ends completed and its
    results.csv reads whole."""
    out = tmp_path / "shared"
    first = subprocess.Popen([sys.executable, "-m", "balloon_app", "run", places["paper"], "--out", str(out),
                              "--stop-time", "6", "--real-time", "1", "--quiet", "--no-live"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while not (out / "results.csv").exists():
            assert first.poll() is None and time.monotonic() < deadline, first.stderr.read() if first.poll() else ""
            time.sleep(0.1)
        for extra in ([], ["--overwrite"]):
            code = main(["run", places["paper"], "--out", str(out), "--stop-time", "1", "--quiet", *extra])
            err = capsys.readouterr().err.strip()
            assert code == 2 and len(err.splitlines()) == 1, err
            assert f"in use by another run (process {first.pid}, " in err and "wait for it" in err
        first.wait(timeout=120)
    finally:
        if first.poll() is None:
            first.kill()
    assert first.returncode in (0, 3), first.stderr.read()
    from orchestrator.results import read_results

    meta = json.loads((out / "metadata.json").read_text())
    assert meta["status"] in ("completed", "degraded") and len(read_results(out)["time"]) == meta["rows_written"]
