"""Native FMUs (compiled C) against their pythonfmu builds, measured in the same run:

1. the doStep cost of BalloonPlant and Ugv at a 0.05 s communication step (set inputs, doStep, get outputs);
2. the paper's 40 s closed loop (LTV-MPC) end to end through `cosim run` (loading, initialisation, steps),
   as a real-time factor, with libcosim on the same native .ssp for comparison;
3. runs of the wind campaign's scenario per core-hour (one process, runs one after another).

    python bench/native_speed.py [--runs N]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import REPO, ensure_built, median, quiet_libcosim  # noqa: E402
from fmu_step_cost import DT, fmi_step_cost as step_cost  # noqa: E402

PAPER = REPO / "balloon_app" / "scenarios" / "paper_closed_loop.toml"
WIND = REPO / "balloon_app" / "scenarios" / "paper_wind.toml"


def end_to_end(archive: Path, out: Path, stop: float = 40.0, record: list | None = None) -> float:
    """Wall seconds of `cosim run` in-process, loading and initialisation included (``record``: the recorded
    variables, default every output at every step)."""
    from orchestrator.run import RunOptions, run

    started = time.perf_counter()
    result = run(archive, RunOptions(out=out, stop_time=stop, overwrite=True, record=record))
    wall = time.perf_counter() - started
    if result.status != "completed":
        raise SystemExit(f"{archive}: {result.error}")
    return wall


def libcosim_end_to_end(archive: Path, stop: float = 40.0) -> float:
    from libcosimpy.CosimExecution import CosimExecution

    quiet_libcosim()
    started = time.perf_counter()
    execution = CosimExecution.from_ssp_file(str(archive), step_size=int(DT * 1e9))
    execution.simulate_until(int(stop * 1e9))
    return time.perf_counter() - started


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=4, help="wind-scenario runs per build (default 4)")
    args = parser.parse_args()
    from balloon_app.build import pack_source

    native = ensure_built() / "fmus"
    with tempfile.TemporaryDirectory(prefix="cosim-bench-") as scratch:
        work = Path(scratch)
        python = work / "python_fmus"
        subprocess.run([sys.executable, str(REPO / "fmus" / "build.py"), "--out", str(python), "--python"],
                       check=True, capture_output=True)
        builds = {"native": native, "pythonfmu": python}
        print(f"doStep cost at a {DT} s communication step (set inputs + doStep + get every Real output), median us:")
        print(f"{'FMU':14s} {'native':>10s} {'pythonfmu':>10s} {'speed-up':>9s}")
        for name, inputs in (("BalloonPlant", {"ugv1.vx": 0.01}), ("Ugv", {"ax": 0.01})):
            costs = {label: step_cost(folder / f"{name}.fmu", inputs) for label, folder in builds.items()}
            print(f"{name:14s} {costs['native']:10.1f} {costs['pythonfmu']:10.1f} "
                  f"{costs['pythonfmu'] / costs['native']:9.1f}")
        archives = {label: pack_source(PAPER, folder, work / f"paper_{label}.ssp") for label, folder in builds.items()}
        print("the paper's 40 s closed loop (LTV-MPC) end to end, loading and initialisation included:")
        from orchestrator.scenario import Endpoint

        walls = {label: end_to_end(archive, work / f"run_{label}") for label, archive in archives.items()}
        walls["native, 1 column"] = end_to_end(archives["native"], work / "run_one_column",
                                              record=[Endpoint("plant", "payload.x")])
        walls["libcosim (native .ssp)"] = libcosim_end_to_end(archives["native"])
        for label, wall in walls.items():
            print(f"  {label:24s} {wall:6.2f} s wall, {40.0 / wall:6.1f} x real time")
        libcosim = walls["libcosim (native .ssp)"]
        print(f"  ours / libcosim on the native .ssp: {walls['native'] / libcosim:.2f} recording every output "
              f"(libcosim records nothing), {walls['native, 1 column'] / libcosim:.2f} recording one column")
        print(f"wind scenario ({WIND.name}, 40 s) runs per core-hour, {args.runs} runs each:")
        rates = {}
        for label, folder in builds.items():
            archive = pack_source(WIND, folder, work / f"wind_{label}.ssp")
            per_run = median([end_to_end(archive, work / f"wind_{label}_{k}") for k in range(args.runs)])
            rates[label] = 3600.0 / per_run
            print(f"  {label:10s} {per_run:6.2f} s per run, {rates[label]:7.0f} runs per core-hour")
        print(f"  native / pythonfmu: {rates['native'] / rates['pythonfmu']:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
