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
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

from orchestrator.application import Application, Command, RunProduct
from orchestrator.cli import main as engine_main
from orchestrator.cli import no_options
from orchestrator.interrupts import InterruptFlag

from .firmware import LINKS, ROBOT_PROGRAMS
from .library import DISTRIBUTION, default_build_folder, model_library

if TYPE_CHECKING:
    from orchestrator.live import LivePage


def add_build_options(build: argparse.ArgumentParser) -> None:
    """The options of ``build``."""
    from cosim.parameters import ROBOT_COUNTS

    build.add_argument("--out", type=Path, default=default_build_folder(),
                       help=f"build folder (default: {default_build_folder()})")
    build.add_argument("--robots", type=int, nargs="+", default=[], metavar="N",
                       help=f"also build BalloonPlant, Mpc and Profile for N robots ({ROBOT_COUNTS[0]} to {ROBOT_COUNTS[-1]}; "
                            "into FMUS/robots-N); the paper's 3 and the shipped scenarios' counts are always built, "
                            "and a run builds the count it needs")


def cmd_build(args: argparse.Namespace) -> int:
    """``build``: the FMUs and every shipped scenario's .ssp."""
    from .build import build_all

    for path in build_all(args.out, tuple(args.robots)):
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
    bench.add_argument("--robot", choices=ROBOT_PROGRAMS, default="emulator",
                       help="the robot program for ugv2: the Python emulator, or the C firmware's host simulation "
                            "(built from firmware/ with make)")
    bench.add_argument("--link", choices=LINKS, default="pty",
                       help="a pseudo-terminal (default) or TCP on 127.0.0.1 (the bridge gets socket://127.0.0.1:PORT)")


def cmd_hil_bench(args: argparse.Namespace) -> int:
    """``hil-bench``: ugv2 on the emulator against the all-simulated run."""
    from .hil_bench import hil_bench

    results = hil_bench(args.scenario, args.out, args.stop_time, rate=args.rate, overwrite=args.overwrite,
                        interrupt=args.interrupt, library=args.application.library, program=args.robot, link=args.link)
    print(f"ugv2 on the {args.robot} at {results['port']}, {args.stop_time:g} s in real time at {args.rate:g} Hz:")
    print(f"  lateness median {results['lateness_median_s'] * 1e3:.2f} ms, p99 {results['lateness_p99_s'] * 1e3:.2f} ms, "
          f"max {results['lateness_max_s'] * 1e3:.2f} ms (at t = {results['lateness_max_at_s']:g} s), "
          f"missed deadlines {results['missed_deadlines']} of {results['steps']}")
    print(f"  work per step p99 {results['work_p99_s'] * 1e3:.2f} ms, max {results['work_max_s'] * 1e3:.2f} ms "
          f"(of {1e3 / args.rate:.0f} ms)")
    print(f"  link round trip median {results['round_trip_median_s'] * 1e3:.2f} ms, "
          f"p99 {results['round_trip_p99_s'] * 1e3:.2f} ms, max {results['round_trip_max_s'] * 1e3:.2f} ms")
    print(f"  payload trajectory against the all-simulated run: max {results['payload_difference_max_m'] * 1e3:.1f} mm, "
          f"RMS {results['payload_difference_rms_m'] * 1e3:.1f} mm")
    return 0


def add_robot_check_options(check: argparse.ArgumentParser) -> None:
    """The options of ``robot-check``."""
    from .robot_check import CheckOptions

    d = CheckOptions()
    check.add_argument("port", help="the robot's serial device, or a pyserial URL (socket://HOST:PORT for WiFi)")
    check.add_argument("--pings", type=int, default=d.pings, help=f"zero commands timed (default {d.pings})")
    check.add_argument("--interval", type=float, default=d.interval, help=f"between pings [s] (default {d.interval:g})")
    check.add_argument("--timeout", type=float, default=d.timeout, help=f"longest wait for an answer [s] (default {d.timeout:g})")
    check.add_argument("--spin", action="store_true", help="turn each wheel in turn (lift the robot off the ground first)")
    check.add_argument("--spin-speed", type=float, default=d.spin_speed, help=f"[rad/s] (default {d.spin_speed:g})")
    check.add_argument("--spin-time", type=float, default=d.spin_time, help=f"per wheel [s] (default {d.spin_time:g})")
    check.add_argument("--baud", type=int, default=d.baud, help=f"serial baud rate (default {d.baud})")


def cmd_robot_check(args: argparse.Namespace) -> int:
    """``robot-check``: version, round trip, dropped frames and (with --spin) each wheel of a robot."""
    from .robot_check import CheckOptions, check_robot

    options = CheckOptions(args.pings, args.interval, args.timeout, args.spin, args.spin_speed, args.spin_time, args.baud)
    report = check_robot(args.port, options, args.interrupt)
    print("\n".join(report.lines))
    return 0 if report.passed else 1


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


def add_animate_options(animate: argparse.ArgumentParser) -> None:
    """The options of ``animate``."""
    from .animation import AnimationOptions

    d = AnimationOptions()
    animate.add_argument("results", type=Path, help="a results folder of `cosim run`")
    animate.add_argument("--out", type=Path, help="the clip to write (default: RESULTS/animation.mp4, or .gif)")
    animate.add_argument("--gif", action="store_true", help="a GIF (pillow) instead of an MP4 (ffmpeg)")
    animate.add_argument("--fps", type=float, default=d.fps, help=f"frames per second (default {d.fps:g})")
    animate.add_argument("--speed", type=float, default=d.speed, help="simulated seconds per second (default 1: real time)")


def cmd_animate(args: argparse.Namespace) -> int:
    """``animate``: the 3D clip of a results folder."""
    from .animation import AnimationOptions, animate

    with frame_progress("animate") as progress:
        print(animate(args.results, args.out, AnimationOptions(fps=args.fps, speed=args.speed, gif=args.gif),
                      args.interrupt, progress))
    return 0


def add_report_options(report: argparse.ArgumentParser) -> None:
    """The options of ``report``."""
    report.add_argument("results", type=Path, help="a results folder of `cosim run`")
    report.add_argument("--out", type=Path, help="the page to write (default: RESULTS/report.html)")
    report.add_argument("--no-animation", action="store_true", help="leave the animation out (it takes longest)")


def cmd_report(args: argparse.Namespace) -> int:
    """``report``: one self-contained HTML page of a results folder."""
    from .report import write_report

    with frame_progress("report: animation") as progress:
        print(write_report(args.results, args.out, animation=not args.no_animation, interrupt=args.interrupt,
                           progress=progress))
    return 0


@contextmanager
def frame_progress(label: str) -> Iterator[Callable[[int, int], None]]:
    """A progress callback for an animation's frames: a bar on a terminal, a line every 10 % otherwise."""
    bar, shown = None, [-1]

    def progress(frame: int, frames: int) -> None:
        nonlocal bar
        if sys.stderr.isatty():
            if bar is None:
                from tqdm import tqdm

                bar = tqdm(total=frames, unit="frame", desc=label)
            bar.n = frame
            bar.refresh()
        elif frame * 10 // frames > shown[0]:
            shown[0] = frame * 10 // frames
            print(f"{label}: frame {frame} of {frames}", file=sys.stderr, flush=True)

    try:
        yield progress
    finally:
        if bar is not None:
            bar.close()


def animate_run(results: Path) -> list[Path]:
    """``run --animate``: the MP4 of the run (a GIF without ffmpeg, said so)."""
    from .animation import animate, clip_options

    with frame_progress("animation") as progress:
        return [animate(results, None, clip_options(), None, progress)]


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
            Command("hil-bench", "the paper's scenario with ugv2 on the robot emulator or firmware, in real time",
                    add_bench_options, cmd_hil_bench),
            Command("animate", "a 3D animation of a results folder (MP4, or GIF with --gif)", add_animate_options,
                    cmd_animate),
            Command("report", "one self-contained HTML page of a results folder (figures, animation, metrics, "
                    "parameters)", add_report_options, cmd_report),
            Command("robot-check", "check a robot on a serial port or URL: version, round trip, dropped frames, wheels",
                    add_robot_check_options, cmd_robot_check),
            Command("validate-model", "replay a measured UGV motion into the plant and compare the payload",
                    add_validate_model_options, cmd_validate_model),
        ),
        plotter=plot_figures,
        live_page=balloon_live_page,
        run_products=(RunProduct("--animate", "write the run's 3D animation (animation.mp4) afterwards", animate_run),),
        metric_sets=(TRACKING,),
        default_metric_set=TRACKING.name,
        distribution=DISTRIBUTION,
    )


def balloon_live_page() -> LivePage:
    """The live view's page (balloon_app.live_page), made when a run serves one."""
    from .live_page import live_page

    return live_page()


def main(argv: list[str] | None = None, interrupt: InterruptFlag | None = None) -> int:
    """The command line (``interrupt``: a flag an entry point installed first, balloon_app.__main__)."""
    return engine_main(argv, application(), interrupt)


if __name__ == "__main__":
    raise SystemExit(main())
