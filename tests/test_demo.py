"""The main demo: the paper's Case 3 lowers the payload, and files are written."""

from __future__ import annotations

import numpy as np
import pytest

from cosim import demo
from cosim.profiles import paper_case
from cosim.simulate import feedforward_command, ring_positions, simulate
from cosim.parameters import PlantParams, UgvParams


def test_demo_writes_csv_and_plot(tmp_path):
    assert demo.main(["--out", str(tmp_path), "--t-end", "8"]) == 0
    header = (tmp_path / "results.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "time" and "payload.z" in header and "tether1.tension" in header
    table = np.loadtxt(tmp_path / "results.csv", delimiter=",", skiprows=1)
    assert table.shape == (161, len(header))
    assert (tmp_path / "case3.png").stat().st_size > 10_000


def test_paper_cases_move_the_payload_as_reported():
    """Case 1 translates the payload along X, Case 2 along Y, Case 3 lowers it (paper, Experiments).

    The balloon-payload system sways afterwards in a slow, lightly damped mode
    (period ~9 s), so the displacement is judged on its mean over 30 s.
    """
    start = ring_positions(demo.DEMO_RING_RADIUS)
    shifts = {}
    for case in (1, 2, 3):
        r = simulate(PlantParams(), UgvParams(), start, feedforward_command(paper_case(case)), t_end=40.0)
        after_move = r.time >= 10.0
        shifts[case] = np.array([r[f"payload.{a}"][after_move].mean() - r[f"payload.{a}"][0] for a in "xyz"])
    distance = paper_case(1)[0].distance  # 0.2 m
    assert shifts[1][0] == pytest.approx(distance, rel=0.25) and abs(shifts[1][1]) < 0.01 and abs(shifts[1][2]) < 0.01
    assert shifts[2][1] == pytest.approx(distance, rel=0.25) and abs(shifts[2][0]) < 0.01 and abs(shifts[2][2]) < 0.01
    assert shifts[3][2] < -0.05 and abs(shifts[3][1]) < 0.01
