"""Campaigns: sampled parameters, a local Dask cluster, one Parquet table, failed runs as rows, resume."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from orchestrator.campaign import CampaignOptions, run_campaign
from orchestrator.campaign_spec import CampaignSpecError, load_spec
from balloon_app.cli import main
from orchestrator.errors import ScenarioError

from .test_run_and_cli import write_toml

SCENARIO = """
name = "campaign_mock"
base_step = 0.05
stop_time = 1.0
fmu_dir = "MOCKS"
connections = ["ramp.y -> c.u"]

[components.ramp]
fmu = "Ramp.fmu"

[components.c]
fmu = "Counter.fmu"

[components.bad]
fmu = "Failing.fmu"
"""

SPEC = """
name = "mock"
scenario = "scenario.toml"
runs = 4
seed = 11

[parameters]
"ramp.slope" = { distribution = "uniform", low = 1.0, high = 3.0 }
"bad.fail_at" = { distribution = "sequence", values = [100.0, 0.5, 100.0, 100.0] }  # run 1 fails at t = 0.5 s
"""


@pytest.fixture
def campaign(tmp_path, mock_fmus) -> Path:
    write_toml(tmp_path / "scenario.toml", mock_fmus, SCENARIO)
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    return spec


def _read_table(path: Path) -> list[dict]:
    import pyarrow.parquet as pq

    return sorted(pq.read_table(path).to_pylist(), key=lambda row: row["run"])


def test_four_runs_on_a_local_cluster_with_one_failing_then_resume(campaign, tmp_path):
    spec = load_spec(campaign)
    out = tmp_path / "out"
    result = run_campaign(spec, out, CampaignOptions(workers=2))
    assert result.executed == 4 and result.skipped == 0
    rows = _read_table(out / "campaign.parquet")
    assert [r["run"] for r in rows] == [0, 1, 2, 3]
    assert [r["status"] for r in rows] == ["completed", "failed", "completed", "completed"]
    assert "bad" in rows[1]["error"] and "0.5" in rows[1]["error"]  # names the component and the time
    assert rows[1]["stopped_at_s"] == pytest.approx(0.5)
    slopes = [r["param.ramp.slope"] for r in rows]
    assert all(1.0 <= s <= 3.0 for s in slopes) and len(set(slopes)) == 4
    assert slopes == [spec.draw(k)["ramp.slope"] for k in range(4)]  # reproducible from the seed and the run
    assert "--set ramp.slope=" in rows[0]["command"]
    kept = run_campaign(spec, out, CampaignOptions(workers=2, keep_failed=True))  # resume, failed rows kept
    assert kept.executed == 0 and kept.skipped == 4
    again = run_campaign(spec, out, CampaignOptions(workers=2))  # resume: the failed run is run again
    assert again.executed == 1 and again.skipped == 3
    (out / "runs" / "run-00002.json").unlink()  # as if interrupted before run 2 finished
    resumed = run_campaign(spec, out, CampaignOptions(workers=2, keep_failed=True))
    assert resumed.executed == 1 and resumed.skipped == 3
    assert [r["param.ramp.slope"] for r in _read_table(out / "campaign.parquet")] == slopes


def test_draws_depend_on_seed_and_run_only(campaign):
    spec = load_spec(campaign)
    first = [spec.draw(k) for k in range(4)]
    assert [spec.draw(k) for k in reversed(range(4))][::-1] == first
    assert [d["bad.fail_at"] for d in first] == [100.0, 0.5, 100.0, 100.0]
    values = np.array([spec.draw(k)["ramp.slope"] for k in range(400)])
    assert values.min() >= 1.0 and values.max() <= 3.0 and abs(values.mean() - 2.0) < 0.1


def test_a_folder_of_another_campaign_is_refused(campaign, tmp_path):
    out = tmp_path / "out"
    run_campaign(load_spec(campaign), out, CampaignOptions(workers=1))
    campaign.write_text(SPEC.replace("seed = 11", "seed = 12"))
    with pytest.raises(ScenarioError, match="holds another campaign"):
        run_campaign(load_spec(campaign), out, CampaignOptions(workers=1))
    replaced = run_campaign(load_spec(campaign), out, CampaignOptions(workers=1, overwrite=True))
    assert replaced.executed == 4 and replaced.skipped == 0


@pytest.mark.parametrize("parameter, message", [
    ('"ghost.slope" = { value = 1.0 }', "refuses parameter 'ghost.slope': no component 'ghost'"),
    ('"ramp.nothing" = { value = 1.0 }', "refuses parameter 'ramp.nothing': component 'ramp' has no variable"),
    ('"ramp.slope" = { value = "steep" }', "4 of 4 runs draw values the scenario refuses; the first, run 0: "
                                           "parameter ramp.slope = 'steep': not a valid Real value"),
])
def test_a_spec_the_scenario_refuses_fails_before_any_run(campaign, tmp_path, capsys, parameter, message):
    campaign.write_text(SPEC.replace('"ramp.slope" = { distribution = "uniform", low = 1.0, high = 3.0 }', parameter))
    assert main(["campaign", str(campaign), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "o" / "runs").exists()


def test_spec_problems_are_listed_together(tmp_path, mock_fmus, capsys):
    spec = tmp_path / "bad.toml"
    spec.write_text('scenario = "missing.ssp"\nruns = 0\ncolour = 1\n[parameters]\n'
                    '"a.b" = { distribution = "gamma" }\n"c.d" = { distribution = "uniform", low = 2, high = 1 }\n')
    with pytest.raises(CampaignSpecError) as caught:
        load_spec(spec)
    text = str(caught.value)
    for expected in ("unknown key 'colour'", "runs = 0", "distribution 'gamma'", "low = 2 > high = 1", "missing.ssp"):
        assert expected in text
    assert main(["campaign", str(spec), "--out", str(tmp_path / "o")]) == 2
    assert "runs = 0" in capsys.readouterr().err


def test_campaign_command_prints_the_summary_and_fails_when_a_run_failed(campaign, tmp_path, capsys):
    assert main(["campaign", str(campaign), "--out", str(tmp_path / "cli"), "--workers", "2", "--quiet"]) == 1
    printed = capsys.readouterr().out
    assert "4 of 4 runs" in printed and "1 failed" in printed
    assert "1 run(s) failed: bad: fmi2DoStep returned discard: mock failure: cannot step past 0.5 s" in printed
    meta = json.loads((tmp_path / "cli" / "metadata.json").read_text())
    assert meta["status"] == "completed" and meta["failed"] == 1 and meta["failures"][0]["count"] == 1
    assert (tmp_path / "cli" / "summary.png").stat().st_size > 1000


def test_an_existing_scheduler_is_used_when_given(campaign, tmp_path):
    """The same campaign on a cluster started elsewhere, reached by its address."""
    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        result = run_campaign(load_spec(campaign), tmp_path / "remote", CampaignOptions(scheduler=cluster.scheduler_address))
    assert result.executed == 4
    assert [r["status"] for r in _read_table(tmp_path / "remote" / "campaign.parquet")].count("failed") == 1


def test_an_unreachable_scheduler_is_a_user_error(campaign, tmp_path):
    with pytest.raises(Exception, match="cannot connect"):
        run_campaign(load_spec(campaign), tmp_path / "nowhere", CampaignOptions(scheduler="tcp://127.0.0.1:9"))
