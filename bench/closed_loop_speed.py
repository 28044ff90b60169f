"""The closed loop's speed as built (`cosim build`), against libcosim on the same .ssp in the same run:

1. the paper's 40 s closed loop through the `cosim` command, process start included (ltv and nmpc), as a
   real-time factor;
2. the same in-process (loading, initialisation, steps), recording every output or one column, and libcosim;
3. runs of the wind campaign's scenario per core-hour (one process, runs one after another).

    python bench/closed_loop_speed.py [--runs N]

(Until d812499 this was bench/native_speed.py, which also measured pythonfmu builds of the native FMUs;
its last output is docs/measured/native_vs_pythonfmu-d812499.txt.)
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
from fmu_step_cost import DT  # noqa: E402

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


def command_line_wall(kind: str, out: Path) -> float:
    """Wall seconds of `cosim run paper_closed_loop --set mpc.controller.kind=KIND` in a new process."""
    started = time.perf_counter()
    subprocess.run([sys.executable, "-m", "balloon_app", "run", "paper_closed_loop", "--out", str(out), "--overwrite",
                    "--quiet", "--set", f"mpc.controller.kind={kind}"], check=True, capture_output=True)
    return time.perf_counter() - started


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=4, help="runs per measurement (medians; default 4)")
    args = parser.parse_args()
    from balloon_app.build import pack_source
    from orchestrator.scenario import Endpoint

    folder = ensure_built() / "fmus"
    with tempfile.TemporaryDirectory(prefix="cosim-bench-") as scratch:
        work = Path(scratch)
        print("the paper's 40 s closed loop through the cosim command, process start included, median of "
              f"{args.runs}:")
        for kind in ("ltv", "nmpc"):
            wall = median([command_line_wall(kind, work / f"command_{kind}") for _ in range(args.runs)])
            print(f"  cosim run, {kind:4s}             {wall:6.2f} s wall, {40.0 / wall:6.1f} x real time")
        archive = pack_source(PAPER, folder, work / "paper.ssp")
        print("the same in-process (LTV-MPC), loading and initialisation included:")
        walls = {"ours": end_to_end(archive, work / "run"),
                 "ours, 1 column": end_to_end(archive, work / "run_one_column", record=[Endpoint("plant", "payload.x")]),
                 "libcosim": libcosim_end_to_end(archive)}
        for label, wall in walls.items():
            print(f"  {label:24s} {wall:6.2f} s wall, {40.0 / wall:6.1f} x real time")
        print(f"  ours / libcosim: {walls['ours'] / walls['libcosim']:.2f} recording every output (libcosim records "
              f"nothing), {walls['ours, 1 column'] / walls['libcosim']:.2f} recording one column")
        wind = pack_source(WIND, folder, work / "wind.ssp")
        per_run = median([end_to_end(wind, work / f"wind_{k}") for k in range(args.runs)])
        theirs = median([libcosim_end_to_end(wind) for _ in range(args.runs)])
        print(f"wind scenario ({WIND.name}, 40 s), {args.runs} runs each: ours {per_run:.2f} s per run, "
              f"{3600.0 / per_run:.0f} runs per core-hour; libcosim {3600.0 / theirs:.0f}; ours / libcosim "
              f"{theirs / per_run:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
