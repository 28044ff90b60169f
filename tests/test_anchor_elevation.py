"""The two readings of the paper's "elevation angle of 30 deg from the equator" (docs/model.md): the plant's
(above the equator) leaves Case 1's payload swinging at a slow, lightly damped tilt-sway mode; below the
equator the same move leaves a much smaller, faster sway. Period from the spectrum, independently of the
bench's peak-picking (bench/anchor_elevation.py)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from balloon_app.build import pack_source
from orchestrator.results import read_results
from orchestrator.run import RunOptions, run

CASE1 = Path(__file__).resolve().parent.parent / "balloon_app" / "scenarios" / "case1.toml"


@pytest.fixture(scope="module")
def case1_both(built_fmus, tmp_path_factory) -> dict[str, dict]:
    folder = tmp_path_factory.mktemp("anchors")
    archive = pack_source(CASE1, built_fmus["BalloonPlant"].parent, folder / "case1.ssp")
    results = {}
    for label, elevation in (("above", math.radians(30.0)), ("below", -math.radians(30.0))):
        out = folder / label
        result = run(archive, RunOptions(out=out, stop_time=60.0, overrides={"plant.tether.attach_elevation": elevation}))
        assert result.status == "completed", result.error
        results[label] = read_results(out)
    return results


def dominant_period(t: np.ndarray, x: np.ndarray, after: float) -> float:
    """The period [s] of the largest spectral peak of x(t) after ``after``, mean removed, zero-padded."""
    keep = t >= after
    signal = (x[keep] - x[keep].mean()) * np.hanning(keep.sum())
    spectrum = np.abs(np.fft.rfft(signal, n=16 * keep.sum()))
    frequencies = np.fft.rfftfreq(16 * keep.sum(), d=float(t[1] - t[0]))
    return 1.0 / frequencies[1 + int(np.argmax(spectrum[1:]))]


def test_the_plants_reading_leaves_the_slow_tilt_sway_mode(case1_both):
    d = case1_both["above"]
    assert dominant_period(d["time"], d["plant.payload.x"], 12.0) == pytest.approx(9.2, abs=0.4)
    late = d["plant.payload.x"][d["time"] >= 40.0]
    assert np.ptp(late) > 0.4  # still swinging by more than 40 cm, 30 s after the move


def test_anchors_below_the_equator_leave_a_smaller_faster_sway(case1_both):
    above, below = case1_both["above"], case1_both["below"]
    window = above["time"] >= 12.0
    assert np.ptp(below["plant.payload.x"][window]) < 0.2 * np.ptp(above["plant.payload.x"][window])
    assert dominant_period(below["time"], below["plant.payload.x"], 12.0) == pytest.approx(3.7, abs=0.4)
    # the same move carries the payload to the same place either way: the robots' centroid moved 0.75 m
    for d in (above, below):
        assert d["plant.payload.x"][window].mean() == pytest.approx(0.75, abs=0.05)
