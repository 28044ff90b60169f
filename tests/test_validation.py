"""`cosim validate-model` on SYNTHETIC logs (cosim.synthetic_log: the emulator's wheel physics with
slip, the plant with a known drag coefficient), and the log reader's checks."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cosim.synthetic_log import SyntheticExperiment, write
from balloon_app.cli import main
from orchestrator.errors import ScenarioError
from balloon_app.validation import read_log, validate_model


@pytest.fixture(scope="module")
def synthetic_log(tmp_path_factory):
    return write(tmp_path_factory.mktemp("log") / "case2.csv", SyntheticExperiment(case=2, balloon_drag=0.6, seed=4))


def test_fit_recovers_the_drag_coefficient_of_a_synthetic_log(synthetic_log, built_fmus, tmp_path):
    """Truth 0.6, start 0.47 (nominal): recovered within 6 % (the replay of filtered motion biases the
    estimate by about -3.5 %, measured on Cases 1 and 2 at 0.47 and 0.6); the fit lowers the error."""
    report = validate_model(synthetic_log, tmp_path / "v", built_fmus["BalloonPlant"].parent,
                            fit=["balloon.drag_coefficient"])
    assert report["synthetic"] is True
    fitted = report["fit"]["values"]["balloon.drag_coefficient"]
    assert fitted == pytest.approx(0.6, rel=0.06)
    assert report["fit"]["errors"]["y"]["rms_m"] < report["errors"]["y"]["rms_m"]
    assert report["fit"]["std"]["balloon.drag_coefficient"] > 0
    assert (tmp_path / "v" / "validation.png").stat().st_size > 10_000
    assert json.loads((tmp_path / "v" / "validation.json").read_text())["samples"] == 401


def test_with_the_true_parameters_the_replay_matches_to_a_few_millimetres(synthetic_log, built_fmus, tmp_path, capsys):
    code = main(["validate-model", str(synthetic_log), "--out", str(tmp_path / "t"), "--fmu-dir",
                 str(built_fmus["BalloonPlant"].parent), "--set", "balloon.drag_coefficient=0.6"])
    assert code == 0
    report = json.loads((tmp_path / "t" / "validation.json").read_text())
    for axis in "xyz":
        assert report["errors"][axis]["rms_m"] < 0.005  # noise 2 mm plus the replay's smoothing
    assert "SYNTHETIC" in capsys.readouterr().out


def test_a_log_with_problems_is_refused_naming_them(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("# a comment\ntime,ugv1.x,payload.x\n" + "\n".join(f"{t},0,0" for t in (0, 1, 1, 2)) + "\n")
    with pytest.raises(ScenarioError) as caught:
        read_log(bad)
    text = str(caught.value)
    assert "missing column 'ugv2.y'" in text and "missing column 'payload.z'" in text and "at least 10" in text


def test_fitting_an_unknown_parameter_is_a_user_error(synthetic_log, built_fmus, tmp_path, capsys):
    code = main(["validate-model", str(synthetic_log), "--out", str(tmp_path / "u"), "--fmu-dir",
                 str(built_fmus["BalloonPlant"].parent), "--fit", "balloon.colour"])
    assert code == 2
    assert "balloon.colour" in capsys.readouterr().err


def test_fits_of_synthetic_logs_with_known_truths_are_unbiased_and_their_sigma_covers_the_truth(built_fmus, tmp_path):
    """Three true balloon drag coefficients, Cases 1 and 2, position noise of 1 and 3 mm (velocities 2.5 and
    7.5 mm/s): the truth within 2 sigma in at least 90 % of the 12 fits, each fit within 5 % and on average
    within 2.5 % (`python bench/fit_coverage.py` prints the bias measured). Until the replay's Profile.fmu
    compared its rows' times within a tolerance, it switched one step late on the log's float times; that lag
    happened to offset the filtered motion's bias, but doubled the replay's error with the true drag on the
    moving axis."""
    from balloon_app.validation import validate_model

    errors, scores = [], []
    for case in (1, 2):
        for truth in (0.4, 0.6, 0.8):
            for noise in (1.0, 3.0):
                experiment = SyntheticExperiment(case=case, balloon_drag=truth, position_noise=1e-3 * noise,
                                                 velocity_noise=2.5e-3 * noise)
                log = write(tmp_path / f"case{case}_{truth}_{noise}.csv", experiment)
                fit = validate_model(log, tmp_path / log.stem, built_fmus["BalloonPlant"].parent,
                                     fit=["balloon.drag_coefficient"])["fit"]
                value, sigma = fit["values"]["balloon.drag_coefficient"], fit["std"]["balloon.drag_coefficient"]
                errors.append((value - truth) / truth)
                scores.append(abs(value - truth) / sigma)
    assert np.mean(np.array(scores) < 2.0) >= 0.9
    assert np.abs(errors).max() < 0.05 and abs(np.mean(errors)) < 0.025


def test_a_four_robot_log_is_replayed_with_all_four_robots(fmus_for_robots, tmp_path):
    """A log made from the four-robot closed loop (its true robot and payload motion, 20 s): the replay with
    BalloonPlant and Profile built for four robots (all four moved) follows it within 1 cm RMS on every axis."""
    from balloon_app.build import pack_source
    from balloon_app.library import SCENARIO_SOURCES
    from orchestrator.results import read_results
    from orchestrator.run import RunOptions, run

    folder = fmus_for_robots(4)["Ugv"].parent
    ssp = pack_source(SCENARIO_SOURCES / "paper_four_robots.toml", folder, tmp_path / "four.ssp")
    run(ssp, RunOptions(out=tmp_path / "run", stop_time=20.0, record_every=2))
    d = read_results(tmp_path / "run")
    columns = ["time", *(f"ugv{i}.{a}" for i in range(1, 5) for a in "xy"), "payload.x", "payload.y", "payload.z"]
    sources = ["time", *(f"ugv{i}.true_{a}" for i in range(1, 5) for a in "xy"),
               *(f"plant.payload.{a}" for a in "xyz")]
    log = tmp_path / "four.csv"
    log.write_text(",".join(columns) + "\n" + "\n".join(",".join(repr(float(d[s][k])) for s in sources)
                                                      for k in range(len(d["time"]))) + "\n")
    report = validate_model(log, tmp_path / "v", folder)
    assert report["robots"] == 4
    for axis in "xyz":
        assert report["errors"][axis]["rms_m"] < 0.01, report["errors"]
