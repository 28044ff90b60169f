"""Honest verdicts: a run that reached its stop time but failed its task ends "degraded" (exit code 3), with
the FMUs' warnings counted in metadata.json and summed up on stderr; a clean run stays "completed"; a campaign
records the verdict of each run and groups the degraded ones."""

from __future__ import annotations

import json

import pytest

from balloon_app.cli import main
from orchestrator.fmu import LogMessage
from orchestrator.messages import MessageLog, summary_lines
from orchestrator.verdict import DEGRADED_EXIT

#: A controller whose every command takes effect 1.5 s after its measurement, after the next 1 s sample was due
#: (cosim.controllers.timing): every sample is late and the payload never reaches its reference.
LATE = ("--set", "mpc.timing.compute_time=budget", "--set", "mpc.timing.compute_budget=1.5")


def test_fmu_messages_are_grouped_by_component_status_and_text_less_its_numbers():
    log = MessageLog()
    for t in (1.0, 2.0, 5.0):
        log.add(LogMessage("mpc", "warning", "", f"t = {t:g} s: controller status 2: braking"), t)
    log.add(LogMessage("mpc", "ok", "", "fine"), 3.0)  # below warning: not kept
    log.add(LogMessage("plant", "error", "", "tether1.tension = 300 N above 200 N"), 6.0)
    data = log.as_data()
    assert [(g["component"], g["status"], g["count"], g["first_time"], g["last_time"]) for g in data] == [
        ("mpc", "warning", 3, 1.0, 5.0), ("plant", "error", 1, 6.0, 6.0)]
    assert data[0]["message"] == "t = 1 s: controller status 2: braking"  # the first, verbatim
    lines = summary_lines(data)
    assert lines[0].startswith("FMU messages: 4 at warning level or above, in 2 kind(s)")
    assert "plant: 1 x error" in lines[1] and "mpc: 3 x warning (t = 1 .. 5 s)" in lines[2]  # the worst first


def test_a_run_whose_controller_is_late_throughout_is_degraded_with_exit_code_3(paper_ssp, tmp_path, capsys):
    code = main(["run", str(paper_ssp), "--out", str(tmp_path / "run"), *LATE, "--quiet"])
    captured = capsys.readouterr()
    assert code == DEGRADED_EXIT == 3
    meta = json.loads((tmp_path / "run" / "metadata.json").read_text())
    assert meta["status"] == "degraded" and meta["stopped_at"] == 40.0
    reasons = " ".join(meta["verdict"]["reasons"])
    assert "status was not ok for" in reasons and "late" in reasons
    assert meta["verdict"]["measured"]["degraded_status_share"] > 0.9
    assert "from its reference" in reasons and meta["verdict"]["measured"]["tracking_max_settled_m"] > 0.5
    mpc = [g for g in meta["fmu_messages"] if g["component"] == "mpc"]
    assert mpc and sum(g["count"] for g in mpc) >= 1 and "controller status 5" in mpc[0]["message"]
    assert "degraded: the controller's status was not ok" in captured.err and "FMU messages:" in captured.err
    assert captured.out.startswith("degraded 40 s")


def test_the_paper_task_is_judged_clean_and_exits_0(paper_ssp, tmp_path, capsys):
    assert main(["run", str(paper_ssp), "--out", str(tmp_path / "run"), "--quiet"]) == 0
    meta = json.loads((tmp_path / "run" / "metadata.json").read_text())
    assert meta["status"] == "completed" and meta["verdict"]["status"] == "clean"
    measured = meta["verdict"]["measured"]
    assert measured["tracking_max_settled_m"] < 0.03 and measured["degraded_status_share"] == 0.0
    assert measured["tension_min_settled_n"] > 1.0
    assert meta["fmu_messages"] == [] and "FMU messages" not in capsys.readouterr().err


def test_a_run_shorter_than_the_settling_says_what_it_could_not_judge(paper_ssp, tmp_path, capsys):
    assert main(["run", str(paper_ssp), "--out", str(tmp_path / "run"), "--stop-time", "10", "--quiet"]) == 0
    assert "not judged: tracking and tensions: the run ended at 10 s, before task.settle_time 30 s" in \
        capsys.readouterr().err


def test_the_task_criteria_survive_the_archive_and_unknown_ones_are_refused(paper_ssp, built_fmus, tmp_path, capsys,
                                                                           monkeypatch):
    from balloon_app.library import SCENARIO_SOURCES
    from orchestrator.run import load_scenario

    from .support import build_folder

    monkeypatch.setenv("COSIM_BUILD_DIR", str(build_folder(built_fmus, tmp_path)))  # its templates read the FMUs
    task = load_scenario(paper_ssp).task_criteria
    assert task == {"tolerance": 0.03, "settle_time": 30.0, "taut": True}
    source = tmp_path / "bad.toml"
    text = (SCENARIO_SOURCES / "paper_closed_loop.toml").read_text().replace("taut = true", "taut = true\nprecision = 1")
    source.write_text(text)
    assert main(["validate", str(source), "--no-init"]) == 2
    assert "task.precision: unknown criterion" in capsys.readouterr().err


CAMPAIGN = """
name = "verdicts"
scenario = "SCENARIO"
runs = 2
seed = 1
stop_time = 40.0
settle_time = 30.0

[parameters]
"mpc.timing.compute_budget" = { distribution = "sequence", values = [0.05, 1.5] }
"mpc.timing.compute_time" = { value = "budget" }
"""


@pytest.mark.parametrize("workers", [1])
def test_a_campaign_records_each_verdict_and_groups_the_degraded_runs(paper_ssp, tmp_path, capsys, workers):
    import pyarrow.parquet as pq

    spec = tmp_path / "spec.toml"
    spec.write_text(CAMPAIGN.replace("SCENARIO", str(paper_ssp)))
    code = main(["campaign", str(spec), "--out", str(tmp_path / "c"), "--workers", str(workers), "--quiet"])
    printed = capsys.readouterr().out
    assert code == DEGRADED_EXIT
    rows = sorted(pq.read_table(tmp_path / "c" / "campaign.parquet").to_pylist(), key=lambda r: r["run"])
    assert [r["status"] for r in rows] == ["completed", "degraded"]
    assert rows[0]["error"] is None and "status was not ok" in rows[1]["error"]
    assert "0 failed, 1 degraded" in printed and "1 run(s) degraded: the controller's status was not ok" in printed
    meta = json.loads((tmp_path / "c" / "metadata.json").read_text())
    assert meta["degraded"] == 1 and meta["failed"] == 0 and meta["degradations"][0]["count"] == 1
