"""The ``cosim`` command: build, run, plot, validate, info.

Exit codes: 0 success; 1 a run failed (an FMU error: its message, the time and
the component are printed, the results so far are kept); 2 a user error (bad
file, unknown variable, bad value: one line, no traceback); 130 interrupted.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .errors import OrchestratorError, ScenarioError
from .interrupts import Interrupted, deferred_interrupts

REPO = Path(__file__).resolve().parent.parent
DEFAULT_BUILD = REPO / "build"


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="cosim", description="FMI co-simulation of the UGV-tethered balloon")
    sub = parser.add_subparsers(dest="command", required=True)

    build = sub.add_parser("build", help="build the FMUs and pack every scenarios/*.toml into an .ssp archive")
    build.add_argument("--out", type=Path, default=DEFAULT_BUILD, help="build folder (default: build/)")
    build.add_argument("--python-fmus", action="store_true",
                       help="build BalloonPlant and Ugv with pythonfmu instead of as native C (to compare the two)")

    run = sub.add_parser("run", help="run a scenario (.toml, .ssp, folder or .ssd)")
    run.add_argument("scenario", type=Path)
    run.add_argument("--out", type=Path, required=True, help="results folder (results.csv, metadata.json)")
    run.add_argument("--stop-time", type=float, help="end time [s] (default: the scenario's)")
    run.add_argument("--events", type=Path, help="timed events, libcosim scenario format (YAML or JSON)")
    run.add_argument("--record", nargs="+", metavar="COMPONENT.VARIABLE",
                     help="variables to record (default: every output); 'comp.*' for all of one component")
    run.add_argument("--record-every", type=int, default=1, help="base steps per recorded row (default 1)")
    run.add_argument("--set", dest="assignments", action="append", default=[], metavar="COMPONENT.PARAMETER=VALUE",
                     help="override a parameter for this run (repeatable), e.g. --set mpc.controller.kind=ltv")
    run.add_argument("--hil", action="append", default=[], metavar="COMPONENT=PORT",
                     help="replace a Ugv component by a robot on a serial port or pyserial URL (repeatable)")
    run.add_argument("--real-time", nargs="?", type=float, const=1.0, metavar="FACTOR",
                     help="pace the run against the wall clock (default factor 1; on by default with --hil)")
    run.add_argument("--base-step", type=float, metavar="SECONDS",
                     help="communication step of every component without its own (default: the scenario's)")
    run.add_argument("--plot", action="store_true", help="draw the figures into the results folder afterwards")
    run.add_argument("--overwrite", action="store_true", help="replace an earlier run's files in the results folder")
    run.add_argument("--quiet", action="store_true", help="no progress bar")

    plot = sub.add_parser("plot", help="draw the paper's figures from a results folder")
    plot.add_argument("results", type=Path)
    plot.add_argument("--out", type=Path, help="folder for the PNG files (default: the results folder)")

    validate = sub.add_parser("validate", help="check a scenario (and event file) without running it")
    validate.add_argument("scenario", type=Path)
    validate.add_argument("--events", type=Path, help="timed events to check against the scenario")
    validate.add_argument("--stop-time", type=float, help="end time [s] the run would use (default: the scenario's)")
    validate.add_argument("--set", dest="assignments", action="append", default=[], metavar="COMPONENT.PARAMETER=VALUE",
                          help="a parameter override the run would use (repeatable)")
    validate.add_argument("--base-step", type=float, metavar="SECONDS", help="the base step the run would use")
    validate.add_argument("--no-init", action="store_true",
                          help="skip the dry initialisation (instantiate and initialise every FMU, no step)")

    sub.add_parser("robot-emulator", add_help=False,
                   help="run the UGV robot emulator (wire protocol on a pty or port); --help for its options")

    bench = sub.add_parser("hil-bench", help="the paper's scenario with ugv2 on the robot emulator, in real time")
    bench.add_argument("--scenario", type=Path, default=DEFAULT_BUILD / "scenarios" / "paper_closed_loop.ssp")
    bench.add_argument("--out", type=Path, default=Path("out/hil_bench"))
    bench.add_argument("--stop-time", type=float, default=40.0)
    bench.add_argument("--rate", type=float, default=20.0, metavar="HZ",
                       help="command rate of the robot and the plant's step (default 20 Hz, the paper's)")
    bench.add_argument("--overwrite", action="store_true", help="replace an earlier bench's files in the folder")

    campaign = sub.add_parser("campaign", help="many runs with sampled parameters on Dask, into one Parquet table")
    campaign.add_argument("spec", type=Path, help="campaign spec (TOML; see orchestrator/campaign_spec.py)")
    campaign.add_argument("--out", type=Path, required=True, help="campaign folder (resumed if it holds this campaign)")
    campaign.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://host:8786")
    campaign.add_argument("--workers", type=int, help="worker processes of the local cluster (default: one per core)")
    campaign.add_argument("--keep-results", action="store_true", help="keep every run's results.csv in OUT/runs/")
    campaign.add_argument("--plot-against", metavar="COMPONENT.PARAMETER", help="x axis of the summary plot")
    campaign.add_argument("--quiet", action="store_true", help="no progress bar")
    campaign.add_argument("--keep-failed", action="store_true",
                          help="on resume, keep the failed runs' rows instead of running them again")
    campaign.add_argument("--overwrite", action="store_true", help="replace another campaign found in the folder")

    check = sub.add_parser("validate-model", help="replay a measured UGV motion into the plant and compare the payload")
    check.add_argument("log", type=Path, help="measured log (CSV; columns in docs/validation.md)")
    check.add_argument("--out", type=Path, required=True, help="folder for validation.json, validation.png and the replay")
    check.add_argument("--fmu-dir", type=Path, default=DEFAULT_BUILD / "fmus", help="folder of the built FMUs")
    check.add_argument("--fit", action="append", default=[], metavar="PARAMETER",
                       help="fit this plant parameter by least squares (repeatable), e.g. balloon.drag_coefficient")
    check.add_argument("--set", dest="assignments", action="append", default=[], metavar="PARAMETER=VALUE",
                       help="a plant parameter for the replay (repeatable)")
    check.add_argument("--cutoff", type=float, default=0.5, help="low-pass cutoff of the replayed motion [Hz] (default 0.5)")
    check.add_argument("--replay", choices=("positions", "velocities"), default="positions",
                       help="replay the derivative of the filtered positions (default, no drift) or the filtered velocities")
    check.add_argument("--overwrite", action="store_true", help="replace an earlier validation's files in the folder")

    info = sub.add_parser("info", help="list components, variables and connections of a scenario")
    info.add_argument("scenario", type=Path)
    info.add_argument("--variables", action="store_true", help="list every variable of every component")
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["robot-emulator"]:  # robot-side code of the cosim library: its own process and options
        import os

        os.execv(sys.executable, [sys.executable, "-m", "cosim.emulator", *argv[1:]])
    with deferred_interrupts() as interrupt:
        args = _parser().parse_args(argv)
        args.interrupt = interrupt
        try:
            return COMMANDS[args.command](args)
        except Interrupted as stop:
            print(f"cosim {args.command}: {stop}", file=sys.stderr)
            return stop.exit_code
        except ScenarioError as error:
            print(f"cosim {args.command}: error: {error}", file=sys.stderr)
            return 2
        except OrchestratorError as error:
            print(f"cosim {args.command}: failed: {error}", file=sys.stderr)
            return 1


def cmd_build(args) -> int:
    from .build import build_all

    for path in build_all(args.out, args.python_fmus):
        print(path)
    return 0


def cmd_run(args) -> int:
    from .recording import parse_recorded
    from .run import RunOptions, parse_assignment, run

    progress, bar = None, None
    if not args.quiet and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=1.0, unit="s", bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} s sim {postfix}")

        def progress(t: float, t_end: float, rtf: float) -> None:
            bar.total = t_end
            bar.n = t
            bar.set_postfix_str(f"RTF {rtf:.2f}", refresh=False)
            bar.refresh()

    options = RunOptions(
        out=args.out, stop_time=args.stop_time, events=args.events,
        record=parse_recorded(args.record) if args.record else None,
        record_every=args.record_every, progress=progress,
        overrides=dict(parse_assignment(a) for a in args.assignments),
        hil=dict(_hil_assignment(a) for a in args.hil), real_time=args.real_time, base_step=args.base_step,
        overwrite=args.overwrite, interrupt=args.interrupt,
    )
    try:
        result = run(args.scenario, options)
    finally:
        if bar is not None:
            bar.close()
    rtf = result.metadata.get("real_time_factor")
    if result.status != "completed":
        kept = (f"results up to t = {result.stopped_at:g} s are in {args.out}" if result.metadata.get("rows_written")
                else f"no results were written; {args.out}/metadata.json says why")
        print(f"cosim run: failed: {result.error}; {kept}", file=sys.stderr)
        return 1
    print(f"completed {result.stopped_at:g} s in {result.wall_time:.2f} s wall (real-time factor {rtf:.2f}); "
          f"results in {args.out}")
    if args.plot:
        from .plotting import plot_results

        for path in plot_results(args.out):
            print(path)
    return 0


def _hil_assignment(text: str) -> tuple[str, str]:
    component, equals, port = text.partition("=")
    if not equals or not component or not port:
        raise ScenarioError(f"--hil {text!r}: must read COMPONENT=PORT, e.g. ugv2=/dev/ttyUSB0")
    return component, port


def cmd_plot(args) -> int:
    from .plotting import plot_results

    for path in plot_results(args.results, args.out):
        print(path)
    return 0


def cmd_validate(args) -> int:
    from .preflight import preflight
    from .run import RunOptions, parse_assignment

    options = RunOptions(out=Path("."), stop_time=args.stop_time, events=args.events, base_step=args.base_step,
                         overrides=dict(parse_assignment(a) for a in args.assignments), interrupt=args.interrupt)
    report = preflight(args.scenario, options, initialize=not args.no_init)
    for warning in report.warnings:
        print(f"warning: {warning}")
    initialised = "" if args.no_init else "; every FMU initialised"
    print(f"{args.scenario}: valid ({report.components} components, {report.connections} connections){initialised}")
    return 0


def cmd_info(args) -> int:
    from .master import load_fmus
    from .run import load_scenario

    scenario = load_scenario(args.scenario)
    fmus = load_fmus(scenario)
    try:
        print(f"scenario {scenario.name}: base step {scenario.base_step_ns / 1e9:g} s, algorithm {scenario.algorithm}, "
              f"stop time {'-' if scenario.stop_ns is None else f'{scenario.stop_ns / 1e9:g} s'}")
        print("components:")
        for c in scenario.components:
            md = fmus[c.name].model_description
            counts = {k: sum(v.causality == k for v in md.modelVariables) for k in ("parameter", "input", "output")}
            print(f"  {c.name}: {c.fmu.name} ({md.modelName}), step {scenario.step_of(c.name) / 1e9:g} s, "
                  f"{counts['parameter']} parameters, {counts['input']} inputs, {counts['output']} outputs, "
                  f"{len(c.parameters)} set")
            if args.variables:
                for v in md.modelVariables:
                    unit = f" [{v.unit}]" if v.unit else ""
                    print(f"      {v.causality:9s} {v.type:7s} {v.name}{unit}  {v.description or ''}")
        print(f"connections ({len(scenario.connections)}):")
        for connection in scenario.connections:
            print(f"  {connection}")
    finally:
        for fmu in {id(f): f for f in fmus.values()}.values():
            fmu.cleanup()
    return 0


def cmd_hil_bench(args) -> int:
    from .hil_bench import hil_bench

    results = hil_bench(args.scenario, args.out, args.stop_time, rate=args.rate, overwrite=args.overwrite,
                        interrupt=args.interrupt)
    print(f"ugv2 on the emulator at {results['port']}, {args.stop_time:g} s in real time at {args.rate:g} Hz:")
    print(f"  lateness median {results['lateness_median_s'] * 1e3:.2f} ms, p99 {results['lateness_p99_s'] * 1e3:.2f} ms, "
          f"max {results['lateness_max_s'] * 1e3:.2f} ms (at t = {results['lateness_max_at_s']:g} s), missed deadlines {results['missed_deadlines']} of {results['steps']}")
    print(f"  work per step p99 {results['work_p99_s'] * 1e3:.2f} ms, max {results['work_max_s'] * 1e3:.2f} ms "
          f"(of {1e3 / args.rate:.0f} ms)")
    print(f"  payload trajectory against the all-simulated run: max {results['payload_difference_max_m'] * 1e3:.1f} mm, "
          f"RMS {results['payload_difference_rms_m'] * 1e3:.1f} mm")
    return 0


def cmd_campaign(args) -> int:
    from .campaign import CampaignOptions, failure_summary, run_campaign
    from .campaign_spec import load_spec

    spec = load_spec(args.spec)
    if args.workers is not None and args.workers < 1:
        raise ScenarioError(f"--workers {args.workers}: must be >= 1")
    bar = None
    if not args.quiet:
        from tqdm import tqdm

        bar = tqdm(total=spec.runs, unit="run", desc=spec.name)

    def progress(finished: int, total: int) -> None:
        if bar is not None:
            bar.n = finished
            bar.refresh()

    options = CampaignOptions(args.scheduler, args.workers, args.keep_results, args.keep_failed, args.overwrite,
                              progress, args.plot_against, args.interrupt)
    try:
        result = run_campaign(spec, args.out, options)
    finally:
        if bar is not None:
            bar.close()
    failures = failure_summary(result.rows)
    failed = sum(n for n, _ in failures)
    print(f"campaign {spec.name}: {len(result.rows)} of {spec.runs} runs in {result.table} "
          f"({result.executed} run now, {result.skipped} already finished), {failed} failed")
    for count, message in failures[:5]:
        print(f"  {count} run(s): {message}")
    if result.summary_plot is not None:
        print(f"summary plot: {result.summary_plot}")
    return 1 if failed else 0


def _print_errors(errors: dict) -> None:
    for axis, e in errors.items():
        print(f"  {axis}: RMS {e['rms_m'] * 1e3:.1f} mm, max {e['max_m'] * 1e3:.1f} mm")


def cmd_validate_model(args) -> int:
    from .run import parse_assignment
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


COMMANDS = {"validate-model": cmd_validate_model, "campaign": cmd_campaign, "hil-bench": cmd_hil_bench, "build": cmd_build, "run": cmd_run, "plot": cmd_plot, "validate": cmd_validate, "info": cmd_info}


if __name__ == "__main__":
    raise SystemExit(main())
