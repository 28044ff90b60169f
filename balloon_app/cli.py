"""The ``cosim`` command: the engine's command line (orchestrator.cli) with the balloon application on it.

Adds build, scenarios, robot-emulator, hil-bench and validate-model; plugs in
the paper's figures (plot, run --plot), the tracking metrics of campaigns, the
parameter presets, the build folder's FMUs and scenarios (run by name), and
the serial-link bridge of --hil.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from orchestrator.application import Application, Command
from orchestrator.cli import main as engine_main
from orchestrator.cli import no_options

from .library import DISTRIBUTION, default_build_folder, model_library


def add_build_options(build: argparse.ArgumentParser) -> None:
    """The options of ``build``."""
    build.add_argument("--out", type=Path, default=default_build_folder(),
                       help=f"build folder (default: {default_build_folder()})")
    build.add_argument("--python-fmus", action="store_true",
                       help="build BalloonPlant, Ugv, Wind and Profile with pythonfmu instead of as native C")


def cmd_build(args: argparse.Namespace) -> int:
    """``build``: the FMUs and every shipped scenario's .ssp."""
    from .build import build_all

    for path in build_all(args.out, args.python_fmus):
        print(path)
    return 0


def cmd_scenarios(args: argparse.Namespace) -> int:
    """``scenarios``: every shipped scenario, one line each, and whether it is built."""
    from .build import require_sources, scenario_summaries

    require_sources()
    built = args.application.library.scenario_folders
    for name, summary in scenario_summaries():
        ready = any((Path(folder) / f"{name}.ssp").exists() for folder in built)
        print(f"{name:18s} {'built' if ready else 'not built'}  {summary}")
    if not any(Path(folder).is_dir() for folder in built):
        print(f"(nothing built in {', '.join(map(str, built))}: run `cosim build` to run scenarios by name)")
    return 0


def robot_emulator(argv: list[str]) -> int:
    """``robot-emulator``: the model library's robot emulator, in its own process with its own options."""
    os.execv(sys.executable, [sys.executable, "-m", "cosim.emulator", *argv])
    return 0  # not reached


def passthrough_only(args: argparse.Namespace) -> int:
    """Never called: the command takes its own argv (Command.passthrough)."""
    raise NotImplementedError(args.command)


def add_bench_options(bench: argparse.ArgumentParser) -> None:
    """The options of ``hil-bench``."""
    bench.add_argument("--scenario", type=Path, default=default_build_folder() / "scenarios" / "paper_closed_loop.ssp")
    bench.add_argument("--out", type=Path, default=Path("out/hil_bench"))
    bench.add_argument("--stop-time", type=float, default=40.0)
    bench.add_argument("--rate", type=float, default=20.0, metavar="HZ",
                       help="command rate of the robot and the plant's step (default 20 Hz, the paper's)")
    bench.add_argument("--overwrite", action="store_true", help="replace an earlier bench's files in the folder")


def cmd_hil_bench(args: argparse.Namespace) -> int:
    """``hil-bench``: ugv2 on the emulator against the all-simulated run."""
    from .hil_bench import hil_bench

    results = hil_bench(args.scenario, args.out, args.stop_time, rate=args.rate, overwrite=args.overwrite,
                        interrupt=args.interrupt, library=args.application.library)
    print(f"ugv2 on the emulator at {results['port']}, {args.stop_time:g} s in real time at {args.rate:g} Hz:")
    print(f"  lateness median {results['lateness_median_s'] * 1e3:.2f} ms, p99 {results['lateness_p99_s'] * 1e3:.2f} ms, "
          f"max {results['lateness_max_s'] * 1e3:.2f} ms (at t = {results['lateness_max_at_s']:g} s), "
          f"missed deadlines {results['missed_deadlines']} of {results['steps']}")
    print(f"  work per step p99 {results['work_p99_s'] * 1e3:.2f} ms, max {results['work_max_s'] * 1e3:.2f} ms "
          f"(of {1e3 / args.rate:.0f} ms)")
    print(f"  payload trajectory against the all-simulated run: max {results['payload_difference_max_m'] * 1e3:.1f} mm, "
          f"RMS {results['payload_difference_rms_m'] * 1e3:.1f} mm")
    return 0


def add_validate_model_options(check: argparse.ArgumentParser) -> None:
    """The options of ``validate-model``."""
    check.add_argument("log", type=Path, help="measured log (CSV; columns in docs/validation.md)")
    check.add_argument("--out", type=Path, required=True, help="folder for validation.json, validation.png and the replay")
    check.add_argument("--fmu-dir", type=Path, default=default_build_folder() / "fmus", help="folder of the built FMUs")
    check.add_argument("--fit", action="append", default=[], metavar="PARAMETER",
                       help="fit this plant parameter by least squares (repeatable), e.g. balloon.drag_coefficient")
    check.add_argument("--set", dest="assignments", action="append", default=[], metavar="PARAMETER=VALUE",
                       help="a plant parameter for the replay (repeatable)")
    check.add_argument("--cutoff", type=float, default=0.5, help="low-pass cutoff of the replayed motion [Hz] (default 0.5)")
    check.add_argument("--replay", choices=("positions", "velocities"), default="positions",
                       help="replay the derivative of the filtered positions (default, no drift) or the filtered velocities")
    check.add_argument("--overwrite", action="store_true", help="replace an earlier validation's files in the folder")


def _print_errors(errors: dict) -> None:
    for axis, e in errors.items():
        print(f"  {axis}: RMS {e['rms_m'] * 1e3:.1f} mm, max {e['max_m'] * 1e3:.1f} mm")


def cmd_validate_model(args: argparse.Namespace) -> int:
    """``validate-model``: replay a measured log into the plant; errors and an optional fit."""
    from orchestrator.run import parse_assignment

    from .validation import validate_model

    plant = dict(parse_assignment(a) for a in args.assignments)
    report = validate_model(args.log, args.out, args.fmu_dir, args.fit, plant, args.cutoff, replay=args.replay,
                            overwrite=args.overwrite, interrupt=args.interrupt)
    label = " (a SYNTHETIC log)" if report["synthetic"] else ""
    print(f"{args.log}{label}: {report['samples']} samples, payload simulated - measured:")
    _print_errors(report["errors"])
    if "fit" in report:
        fit = report["fit"]
        print(f"fitted in {fit['evaluations']} replays:")
        for name, value in fit["values"].items():
            print(f"  {name} = {value:.4g} +- {fit['std'][name]:.2g} (1 sigma)")
        _print_errors(fit["errors"])
    print(f"plot: {report['plot']}")
    return 0


def plot_figures(results: Path, out: Path | None) -> list[Path]:
    """The paper's figures of a results folder (balloon_app.figures)."""
    from .figures import plot_results

    return plot_results(results, out)


def application() -> Application:
    """The balloon application as the engine sees it."""
    from .metrics import TRACKING

    return Application(
        prog="cosim",
        description="FMI co-simulation of the UGV-tethered balloon (Wanner et al.) on a generic FMI 2.0 master",
        library=model_library(),
        commands=(
            Command("build", "build the FMUs and pack every shipped scenario into an .ssp archive",
                    add_build_options, cmd_build),
            Command("scenarios", "list the shipped scenarios, one line each", no_options, cmd_scenarios),
            Command("robot-emulator", "run the UGV robot emulator (wire protocol on a pty or port); --help for "
                    "its options", no_options, passthrough_only, passthrough=robot_emulator),
            Command("hil-bench", "the paper's scenario with ugv2 on the robot emulator, in real time",
                    add_bench_options, cmd_hil_bench),
            Command("validate-model", "replay a measured UGV motion into the plant and compare the payload",
                    add_validate_model_options, cmd_validate_model),
        ),
        plotter=plot_figures,
        metric_sets=(TRACKING,),
        default_metric_set=TRACKING.name,
        distribution=DISTRIBUTION,
    )


def main(argv: list[str] | None = None) -> int:
    """The ``cosim`` entry point."""
    return engine_main(argv, application())


if __name__ == "__main__":
    raise SystemExit(main())
