"""Campaigns: sampled parameters, a local Dask cluster, one Parquet table, failed runs as rows, resume."""

from __future__ import annotations

import json
import time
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


MISBEHAVING = """
name = "campaign_faults"
base_step = 0.1
stop_time = 2.0
fmu_dir = "MOCKS"

[components.m]
fmu = "Misbehaving.fmu"
parameters = PARAMETERS
"""


def fault_spec(tmp_path, mock_fmus, parameters: str, runs: int = 2) -> Path:
    write_toml(tmp_path / "faults.toml", mock_fmus, MISBEHAVING.replace("PARAMETERS", parameters))
    spec = tmp_path / "faults_spec.toml"
    spec.write_text(f'name = "faults"\nscenario = "faults.toml"\nruns = {runs}\n')
    return spec


def test_a_run_whose_worker_dies_is_run_again_on_another_worker(tmp_path, mock_fmus):
    marker = tmp_path / "exited-once"
    spec = fault_spec(tmp_path, mock_fmus, f'{{ exit_at = 0.5, exit_marker = "{marker}" }}', runs=1)
    result = run_campaign(load_spec(spec), tmp_path / "out", CampaignOptions(workers=2))
    assert marker.exists()  # a worker did die in the run
    assert [r["status"] for r in result.rows] == ["completed"]


def test_a_run_over_its_wall_time_limit_is_a_failed_row(tmp_path, mock_fmus):
    spec = fault_spec(tmp_path, mock_fmus, "{ sleep_per_step = 0.2 }")  # 20 steps: 4 s each run
    result = run_campaign(load_spec(spec), tmp_path / "out", CampaignOptions(workers=2, run_timeout=1.0))
    assert [r["status"] for r in result.rows] == ["failed", "failed"]
    assert all("longer than its wall-time limit of 1 s" in r["error"] for r in result.rows)
    assert all(r["stopped_at_s"] < 2.0 for r in result.rows)


def test_a_campaign_whose_runs_never_finish_ends_at_its_no_progress_timeout(tmp_path, mock_fmus, capsys):
    spec = fault_spec(tmp_path, mock_fmus, "{ sleep_per_step = 30.0 }")  # a run that would take 10 minutes
    started = time.monotonic()
    code = main(["campaign", str(spec), "--out", str(tmp_path / "out"), "--workers", "1", "--quiet",
                 "--no-progress-timeout", "4"])
    assert code == 1 and time.monotonic() - started < 60
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no run finished in 4 s (2 waiting)" in err[0] and "resume" in err[0]
    assert json.loads((tmp_path / "out" / "metadata.json").read_text())["status"] == "failed"


def test_an_interrupt_as_the_last_runs_finish_still_ends_as_interrupted(campaign, tmp_path):
    from orchestrator.interrupts import Interrupted, InterruptFlag

    flag = InterruptFlag()

    def progress(finished: int, total: int) -> None:
        if finished == total:  # the signal lands once every run is done, before the campaign ends
            flag.request(2, "a test")

    with pytest.raises(Interrupted):
        run_campaign(load_spec(campaign), tmp_path / "late", CampaignOptions(workers=2, progress=progress,
                                                                             interrupt=flag))
    meta = json.loads((tmp_path / "late" / "metadata.json").read_text())
    assert meta["status"] == "interrupted" and meta["finished"] == 4


def test_the_local_cluster_refuses_a_process_without_its_credentials(tmp_path):
    """`Client(address).run_on_scheduler(os.getpid)` from another process ran code inside the campaign; now
    the local cluster speaks TLS with credentials made for it, and a stranger cannot connect at all."""
    import subprocess
    import sys

    from orchestrator.cluster import ClusterOptions, dask_client

    with dask_client(ClusterOptions(workers=1), tmp_path / "scratch") as client:
        address = client.scheduler.address
        assert address.startswith("tls://127.0.0.1:")
        assert client.submit(sum, [1, 2], pure=False).result() == 3  # the campaign's own client works
        for tried in (address, address.replace("tls://", "tcp://")):
            stranger = subprocess.run([sys.executable, "-c", (
                "import os, sys\nfrom distributed import Client\n"
                "try:\n    c = Client(sys.argv[1], timeout=5)\n    print('RAN', c.run_on_scheduler(os.getpid))\n"
                "except Exception as e:\n    print('REFUSED', type(e).__name__)\n"), tried],
                capture_output=True, text=True, timeout=120)
            assert "REFUSED" in stranger.stdout and "RAN" not in stranger.stdout, (tried, stranger.stdout, stranger.stderr)


@pytest.mark.parametrize("options, expected", [
    (["--scheduler", "foo://127.0.0.1:8786"], "--scheduler foo://127.0.0.1:8786: must be tcp://HOST:PORT or tls://HOST:PORT"),
    (["--scheduler", "127.0.0.1:8786"], "must be tcp://HOST:PORT or tls://HOST:PORT"),
    (["--scheduler", "tls://127.0.0.1:9"], "a TLS connection needs credentials: give --tls-ca-file"),
    (["--scheduler", "tls://127.0.0.1:9", "--tls-cert", "nope.pem"], "--tls-cert nope.pem: no such file"),
    (["--scheduler", "tcp://127.0.0.1:9", "--tls-key", "k.pem"], "--tls-key need a tls:// scheduler"),
    (["--run-timeout", "0"], "--run-timeout 0.0 s: must be a finite time > 0"),
    (["--no-progress-timeout", "nan"], "--no-progress-timeout nan s: must be a finite time > 0"),
])
def test_bad_cluster_options_are_one_line_before_anything_is_written(campaign, tmp_path, capsys, options, expected):
    out = tmp_path / "never"
    code = main(["campaign", str(campaign), "--out", str(out), "--quiet", *options])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and expected in err and "Traceback" not in err, err
    assert not out.exists()


def pem_files(security, folder: Path) -> dict[str, Path]:
    """The temporary Security's PEM texts as files (as a cluster's administrator hands them out)."""
    files = {}
    for name, text in (("ca", security.tls_ca_file), ("cert", security.tls_client_cert),
                       ("key", security.tls_client_key)):
        files[name] = folder / f"{name}.pem"
        files[name].write_text(text)
    return files


def test_a_tls_scheduler_is_reached_with_the_files_given(campaign, tmp_path, capsys):
    from distributed import LocalCluster
    from distributed.security import Security

    security = Security.temporary()
    files = pem_files(security, tmp_path)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None, protocol="tls://",
                      host="127.0.0.1", security=security) as cluster:
        code = main(["campaign", str(campaign), "--out", str(tmp_path / "tls"), "--quiet", "--scheduler",
                     cluster.scheduler_address, "--tls-ca-file", str(files["ca"]), "--tls-cert", str(files["cert"]),
                     "--tls-key", str(files["key"])])
    assert code == 1  # one of the four runs fails by design (SPEC)
    assert "4 of 4 runs" in capsys.readouterr().out


def test_workers_need_no_shared_filesystem(campaign, tmp_path):
    """A scheduler and a worker started in other working folders with another HOME: the scenario reaches the
    worker as an archive, the results come back through Dask (--keep-results), and the worker's own cache
    holds the archive under its HOME."""
    import os
    import socket
    import subprocess
    import sys

    elsewhere, home = tmp_path / "elsewhere", tmp_path / "home"
    elsewhere.mkdir()
    home.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("COSIM_CACHE_DIR", "XDG_CACHE_HOME")}
    env["HOME"] = str(home)
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    scheduler = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                                  "--port", str(port), "--no-dashboard"], cwd=elsewhere, env=env,
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--nworkers", "1",
                               "--nthreads", "1", "--no-dashboard"], cwd=elsewhere, env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        from distributed import Client

        with Client(address, timeout=60) as client:
            client.wait_for_workers(1, timeout=120)
        result = run_campaign(load_spec(campaign), tmp_path / "remote",
                              CampaignOptions(scheduler=address, keep_results=True))
    finally:
        for process in (worker, scheduler):
            process.terminate()
            process.wait(timeout=60)
    assert result.executed == 4 and [r["status"] for r in result.rows].count("completed") == 3
    kept = sorted((tmp_path / "remote" / "runs").glob("run-*/results.csv"))
    assert len(kept) == 4 and all(len(p.read_text().splitlines()) > 10 for p in kept[:1])
    assert list((home / ".cache" / "cosim-orchestrator" / "campaign").glob("*/scenario.ssp"))


def test_workers_that_reuse_their_instances_give_the_rows_of_fresh_instances(paper_ssp, tmp_path):
    """The paper's closed loop, four runs with other payload masses and winds on two workers: the rows with the
    instances reused through fmi2Reset (the default) equal those with every run's FMUs instantiated anew."""
    from balloon_app.cli import application

    spec_file = tmp_path / "spec.toml"
    spec_file.write_text(f'name = "reuse"\nscenario = "{paper_ssp}"\nruns = 4\nseed = 3\nstop_time = 12.0\n'
                         'settle_time = 8.0\n\n[parameters]\n'
                         '"plant.payload.mass" = { distribution = "uniform", low = 0.9, high = 1.1 }\n')
    app = application()
    spec = load_spec(spec_file, app)
    reused = run_campaign(spec, tmp_path / "reused", CampaignOptions(workers=2, library=app.library))
    fresh = run_campaign(spec, tmp_path / "fresh", CampaignOptions(workers=2, library=app.library,
                                                                   reuse_instances=False))
    measured_on_the_wall_clock = {"wall_time_s", "solve_time_median_s", "solve_time_max_s"}
    rows = [[{k: v for k, v in row.items() if k not in measured_on_the_wall_clock}
             for row in _read_table(result.table)] for result in (reused, fresh)]
    assert rows[0] == rows[1]
    assert all(row["status"] == "completed" for row in rows[0]) and all(np.isfinite(row["tracking_rms_m"])
                                                                        for row in rows[0])
    assert len({row["tracking_rms_m"] for row in rows[0]}) == 4


def _has_a_pool() -> bool:
    from orchestrator.cluster import worker_pool

    return worker_pool() is not None


def test_every_worker_of_a_campaign_has_an_instance_pool(tmp_path):
    from orchestrator.cluster import ClusterOptions, InstanceReuse, dask_client, worker_pool

    assert worker_pool() is None  # outside a worker
    with dask_client(ClusterOptions(workers=2), tmp_path / "scratch") as client:
        client.register_plugin(InstanceReuse())
        assert client.gather([client.submit(_has_a_pool, pure=False) for _ in range(4)]) == [True] * 4
