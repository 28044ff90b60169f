"""The command frame: the engine's commands, plus whatever an Application registers.

Engine commands: run, validate, info, plot, campaign, pack, scenarios, cache. An
application (orchestrator.application) adds its own and supplies presets,
figures, metrics and a hardware bridge; ``main(argv, application)`` is the
whole command line.

Exit codes: 0 success; 1 a run failed (an FMU error: its message, the time and
the component are printed, the results so far are kept); 2 a user error (bad
file, unknown variable, bad value: one line, no traceback); 3 a run reached its
stop time but failed its task (the application's verdict, orchestrator.verdict:
the reasons in one line); 130 interrupted (143 by SIGTERM).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from typing import TYPE_CHECKING

from .application import ENGINE, Application, Command
from .errors import OrchestratorError, ScenarioError
from .interrupts import Interrupted, InterruptFlag, deferred_interrupts
from .messages import summary_lines
from .verdict import DEGRADED_EXIT

if TYPE_CHECKING:
    from .run import RunOptions


def add_run_options(run: argparse.ArgumentParser) -> None:
    """The options of ``run``."""
    run.add_argument("scenario", type=Path, help="a .toml, .ssp, folder or .ssd, or the name of a built scenario")
    run.add_argument("--out", type=Path, required=True, help="results folder (results.csv, metadata.json)")
    run.add_argument("--stop-time", type=float, help="end time [s] (default: the scenario's)")
    run.add_argument("--events", type=Path, help="timed events, libcosim scenario format (YAML or JSON)")
    run.add_argument("--record", nargs="+", metavar="COMPONENT.VARIABLE",
                     help="variables to record (default: every output); 'comp.*' for all of one component")
    run.add_argument("--record-every", type=int, default=1, help="base steps per recorded row (default 1)")
    add_set_option(run, "override a parameter for this run (repeatable): COMPONENT.PARAMETER=VALUE for one "
                        "component, SHARED=VALUE for every parameter a shared one is bound to")
    run.add_argument("--hil", action="append", default=[], metavar="COMPONENT=PORT",
                     help="replace a component by the application's hardware bridge on a serial port or "
                          "pyserial URL (repeatable)")
    run.add_argument("--real-time", nargs="?", type=float, const=1.0, metavar="FACTOR",
                     help="pace the run against the wall clock (default factor 1; on by default with --hil)")
    run.add_argument("--base-step", type=float, metavar="SECONDS",
                     help="communication step of every component without its own (default: the scenario's)")
    run.add_argument("--plot", action="store_true", help="draw the figures into the results folder afterwards")
    live = run.add_mutually_exclusive_group()
    live.add_argument("--live", dest="live", action="store_true", default=None,
                      help="serve a live view with a Stop button on 127.0.0.1 (a free port, printed); on with --hil")
    live.add_argument("--no-live", dest="live", action="store_false", help="no live view, also with --hil")
    run.add_argument("--overwrite", action="store_true", help="replace an earlier run's files in the results folder")
    run.add_argument("--quiet", action="store_true", help="no progress bar")


def add_set_option(parser: argparse.ArgumentParser, text: str) -> None:
    """The repeatable ``--set NAME=VALUE`` option."""
    parser.add_argument("--set", dest="assignments", action="append", default=[], metavar="NAME=VALUE", help=text)


def add_validate_options(validate: argparse.ArgumentParser) -> None:
    """The options of ``validate``."""
    validate.add_argument("scenario", type=Path)
    validate.add_argument("--events", type=Path, help="timed events to check against the scenario")
    validate.add_argument("--stop-time", type=float, help="end time [s] the run would use (default: the scenario's)")
    add_set_option(validate, "a parameter override the run would use (repeatable)")
    validate.add_argument("--base-step", type=float, metavar="SECONDS", help="the base step the run would use")
    validate.add_argument("--no-init", action="store_true",
                          help="skip the dry initialisation (instantiate and initialise every FMU, no step)")


def add_info_options(info: argparse.ArgumentParser) -> None:
    """The options of ``info``."""
    info.add_argument("scenario", type=Path)
    info.add_argument("--variables", action="store_true", help="list every variable of every component")


def add_plot_options(plot: argparse.ArgumentParser) -> None:
    """The options of ``plot``."""
    plot.add_argument("results", type=Path)
    plot.add_argument("--out", type=Path, help="folder for the PNG files (default: the results folder)")


def add_campaign_options(campaign: argparse.ArgumentParser) -> None:
    """The options of ``campaign``."""
    campaign.add_argument("spec", type=Path, help="campaign spec (TOML; see orchestrator/campaign_spec.py)")
    campaign.add_argument("--out", type=Path, required=True, help="campaign folder (resumed if it holds this campaign)")
    campaign.add_argument("--scheduler", metavar="ADDRESS",
                          help="an existing Dask scheduler: tcp://HOST:PORT, or tls://HOST:PORT with the --tls-* files "
                               "or Dask's distributed.comm.tls.* configuration (default: a local cluster over TLS)")
    campaign.add_argument("--tls-ca-file", type=Path, metavar="PEM", help="the CA of a tls:// scheduler's certificates")
    campaign.add_argument("--tls-cert", type=Path, metavar="PEM", help="this client's certificate for a tls:// scheduler")
    campaign.add_argument("--tls-key", type=Path, metavar="PEM", help="the key of --tls-cert")
    campaign.add_argument("--run-timeout", type=float, metavar="SECONDS",
                          help="wall time after which a run ends as failed (default: 10 x its simulated time, >= 60 s)")
    campaign.add_argument("--no-progress-timeout", type=float, metavar="SECONDS",
                          help="end the campaign (exit 1, rows kept) when no run finishes for this long "
                               "(default: twice the run timeout + 60 s)")
    campaign.add_argument("--workers", type=int, help="worker processes of the local cluster (default: one per core)")
    campaign.add_argument("--keep-results", action="store_true", help="keep every run's results.csv in OUT/runs/")
    campaign.add_argument("--plot-against", metavar="COMPONENT.PARAMETER", help="x axis of the summary plot")
    campaign.add_argument("--quiet", action="store_true", help="no progress bar")
    campaign.add_argument("--keep-failed", action="store_true",
                          help="on resume, keep the failed runs' rows instead of running them again")
    campaign.add_argument("--overwrite", action="store_true", help="replace another campaign found in the folder")
    campaign.add_argument("--fresh-instances", action="store_true",
                          help="load and instantiate every run's FMUs anew (default: a worker reuses them through "
                               "fmi2Reset; for an FMU whose reset does not bring back its start)")


def add_pack_options(pack: argparse.ArgumentParser) -> None:
    """The options of ``pack``."""
    pack.add_argument("source", type=Path, help="a TOML scenario")
    pack.add_argument("--out", type=Path, required=True, help="the .ssp archive to write")
    pack.add_argument("--fmu-dir", type=Path, help="take the FMUs by file name from this folder")


def add_cache_options(cache: argparse.ArgumentParser) -> None:
    """The options of ``cache``."""
    action = cache.add_mutually_exclusive_group()
    action.add_argument("--prune", action="store_true",
                        help="remove least recently used entries down to the bound (COSIM_CACHE_MAX_BYTES)")
    action.add_argument("--clean", action="store_true", help="remove every entry (when no run is using them)")


def no_options(parser: argparse.ArgumentParser) -> None:
    """A command without options."""


def build_parser(application: Application, chosen: str | None = None) -> argparse.ArgumentParser:
    """The whole command line: the engine's commands and the application's. With ``chosen`` (the command the
    arguments name) only that command's options are added: configuring one may import what only it needs
    (``run`` then starts without the modules of the application's other commands); the list of commands and
    their help lines stay whole."""
    parser = argparse.ArgumentParser(prog=application.prog, description=application.description)
    sub = parser.add_subparsers(dest="command", required=True)
    for command in (*engine_commands(application), *application.commands):
        if command.passthrough is not None:
            sub.add_parser(command.name, add_help=False, help=command.help)
            continue
        command_parser = sub.add_parser(command.name, help=command.help)
        if chosen is not None and command.name != chosen:
            continue
        command.configure(command_parser)
        if command.name == "run":
            for product in application.run_products:
                command_parser.add_argument(product.flag, action="store_true", help=product.help)
    return parser


def main(argv: list[str] | None = None, application: Application = ENGINE,
         interrupt: InterruptFlag | None = None) -> int:
    """Parse ``argv`` and run the command; returns the exit code (see the module docstring).

    ``interrupt``: a flag whose handlers the entry point installed before its imports (orchestrator.__main__).
    """
    argv = sys.argv[1:] if argv is None else argv
    commands = {c.name: c for c in (*engine_commands(application), *application.commands)}
    chosen = commands.get(argv[0]) if argv else None
    if chosen is not None and chosen.passthrough is not None:
        return chosen.passthrough(argv[1:])
    with deferred_interrupts(interrupt) as interrupt:
        args = build_parser(application, None if chosen is None else chosen.name).parse_args(argv)
        args.interrupt = interrupt
        args.application = application
        try:
            code = commands[args.command].execute(args)
            # a signal after the command's last look at the flag (its work done) still ends it with the signal's code
            interrupt.raise_if_requested("after the command had done its work (what it wrote is whole)")
            return code
        except Interrupted as stop:
            print(f"{application.prog} {args.command}: {stop}", file=sys.stderr)
            return stop.exit_code
        except ScenarioError as error:
            print(f"{application.prog} {args.command}: error: {error}", file=sys.stderr)
            return 2
        except OrchestratorError as error:
            print(f"{application.prog} {args.command}: failed: {error}", file=sys.stderr)
            return 1


def engine_commands(application: Application) -> tuple[Command, ...]:
    """The engine's own commands (the application's of the same name take their place)."""
    own = {c.name for c in application.commands}
    return tuple(c for c in (
        Command("run", "run a scenario (.toml, .ssp, folder, .ssd, or a built scenario's name)", add_run_options, cmd_run),
        Command("plot", "draw the figures of a results folder", add_plot_options, cmd_plot),
        Command("validate", "check a scenario (and event file) without running it", add_validate_options, cmd_validate),
        Command("info", "list components, shared parameters, variables and connections of a scenario",
                add_info_options, cmd_info),
        Command("campaign", "many runs with sampled parameters on Dask, into one Parquet table",
                add_campaign_options, cmd_campaign),
        Command("pack", "pack a TOML scenario and its FMUs into an .ssp archive", add_pack_options, cmd_pack),
        Command("scenarios", "list the built scenarios that can be run by name", no_options, cmd_scenarios),
        Command("cache", "list, size, prune or clean the cache of unpacked archives", add_cache_options, cmd_cache),
    ) if c.name not in own)


def run_options(args: argparse.Namespace, **extra) -> "RunOptions":
    """RunOptions from the parsed ``run`` / ``validate`` options."""
    from .run import RunOptions, parse_assignment

    application: Application = args.application
    return RunOptions(out=getattr(args, "out", None) or Path("."), stop_time=args.stop_time, events=args.events,
                      base_step=args.base_step, overrides=dict(parse_assignment(a) for a in args.assignments),
                      interrupt=args.interrupt, library=application.library, distribution=application.distribution,
                      **extra)


def cmd_run(args: argparse.Namespace) -> int:
    """``run``: one run into --out; exit 1 if it failed."""
    from .recording import parse_recorded
    from .run import run

    progress, bar = None, None
    if not args.quiet and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=1.0, unit="s", bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} s sim {postfix}")

        def progress(t: float, t_end: float, rtf: float) -> None:
            bar.total = t_end
            bar.n = t
            bar.set_postfix_str(f"RTF {rtf:.2f}", refresh=False)
            bar.refresh()

    options = run_options(args, record=parse_recorded(args.record) if args.record else None,
                          record_every=args.record_every, progress=progress,
                          hil=dict(_hil_assignment(a) for a in args.hil), real_time=args.real_time,
                          overwrite=args.overwrite, live=args.live, live_page=args.application.live_page,
                          announce=lambda url: print(f"live view: {url}", file=sys.stderr, flush=True))
    try:
        result = run(args.scenario, options)
    finally:
        if bar is not None:
            bar.close()
    rtf = result.metadata.get("real_time_factor")
    for line in summary_lines(result.metadata.get("fmu_messages", [])):
        print(line, file=sys.stderr)
    if not result.finished:
        kept = (f"results up to t = {result.stopped_at:g} s are in {args.out}" if result.metadata.get("rows_written")
                else f"no results were written; {args.out}/metadata.json says why")
        print(f"{args.application.prog} run: failed: {result.error}; {kept}", file=sys.stderr)
        return 1
    print(f"{result.status} {result.stopped_at:g} s in {result.wall_time:.2f} s wall (real-time factor {rtf:.2f}); "
          f"results in {args.out}")
    for note in result.verdict.unjudged:
        print(f"{args.application.prog} run: not judged: {note}", file=sys.stderr)
    if result.verdict.degraded:
        print(f"{args.application.prog} run: degraded: {result.verdict.reason}", file=sys.stderr)
    if args.plot:
        for path in plot_folder(args.application, args.out, None):
            print(path)
    for product in args.application.run_products:
        if getattr(args, product.flag.lstrip("-").replace("-", "_"), False):
            for path in product.make(args.out):
                print(path)
    return DEGRADED_EXIT if result.verdict.degraded else 0


def _hil_assignment(text: str) -> tuple[str, str]:
    component, equals, port = text.partition("=")
    if not equals or not component or not port:
        raise ScenarioError(f"--hil {text!r}: must read COMPONENT=PORT, e.g. arm2=/dev/ttyUSB0")
    return component, port


def plot_folder(application: Application, results: Path, out: Path | None) -> list[Path]:
    """The application's figures of a results folder (the engine's generic ones if it has none)."""
    if application.plotter is not None:
        return application.plotter(Path(results), out)
    from .results import plot_columns

    return plot_columns(Path(results), out)


def cmd_plot(args: argparse.Namespace) -> int:
    """``plot``: figures of a results folder."""
    for path in plot_folder(args.application, args.results, args.out):
        print(path)
    return 0


def cmd_validate(args: argparse.Namespace) -> int:
    """``validate``: everything a run would refuse, without running."""
    from .preflight import preflight

    report = preflight(args.scenario, run_options(args), initialize=not args.no_init)
    for warning in report.warnings:
        print(f"warning: {warning}")
    initialised = "" if args.no_init else "; every FMU initialised"
    print(f"{args.scenario}: valid ({report.components} components, {report.connections} connections){initialised}")
    return 0


def cmd_info(args: argparse.Namespace) -> int:
    """``info``: components, shared parameters, variables and connections."""
    from .master import load_fmus
    from .run import load_scenario

    scenario = load_scenario(args.scenario, args.application.library)
    fmus = load_fmus(scenario, args.application.library.missing_fmu_hint)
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
        preset = f" (from preset {scenario.preset!r})" if scenario.preset else ""
        print(f"shared parameters ({len(scenario.shared)}){preset}:")
        for p in scenario.shared:
            print(f"  {p.name} = {p.value!r} -> {', '.join(str(b) for b in p.bindings)}")
        templated = {c for _, expansion in scenario.templates for c in expansion}
        written = [c for c in scenario.connections if c not in templated]
        print(f"connections ({len(scenario.connections)}: {len(written)} written, {len(templated)} from templates):")
        for connection in written:
            print(f"  {connection}")
        if scenario.templates:
            print(f"templates ({len(scenario.templates)}):")
            for description, expansion in scenario.templates:
                print(f"  {description}")
                for connection in expansion:
                    print(f"    {connection}")
    finally:
        for fmu in {id(f): f for f in fmus.values()}.values():
            fmu.cleanup()
    return 0


def cmd_campaign(args: argparse.Namespace) -> int:
    """``campaign``: many runs on Dask; exit 1 if any failed, else 3 if any was degraded."""
    from .campaign import CampaignOptions, failure_summary, run_campaign
    from .campaign_spec import load_spec

    spec = load_spec(args.spec, args.application)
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
                              progress, args.plot_against, args.interrupt, args.application.library,
                              args.tls_ca_file, args.tls_cert, args.tls_key, args.run_timeout, args.no_progress_timeout,
                              reuse_instances=not args.fresh_instances)
    try:
        result = run_campaign(spec, args.out, options)
    finally:
        if bar is not None:
            bar.close()
    failures, degradations = failure_summary(result.rows), failure_summary(result.rows, "degraded")
    failed, degraded = sum(n for n, _ in failures), sum(n for n, _ in degradations)
    print(f"campaign {spec.name}: {len(result.rows)} of {spec.runs} runs in {result.table} "
          f"({result.executed} run now, {result.skipped} already finished), {failed} failed, {degraded} degraded")
    for count, message in failures[:5]:
        print(f"  {count} run(s) failed: {message}")
    for count, message in degradations[:5]:
        print(f"  {count} run(s) degraded: {message}")
    if result.summary_plot is not None:
        print(f"summary plot: {result.summary_plot}")
    return 1 if failed else DEGRADED_EXIT if degraded else 0


def cmd_pack(args: argparse.Namespace) -> int:
    """``pack``: a TOML scenario into an .ssp archive."""
    from .outputs import writable_folder
    from .packing import pack_scenario

    if args.out.suffix != ".ssp":
        raise ScenarioError(f"--out {args.out}: must name an .ssp file")
    writable_folder(args.out.parent)
    print(pack_scenario(args.source, args.out, args.fmu_dir, args.application.library))
    return 0


def cmd_scenarios(args: argparse.Namespace) -> int:
    """``scenarios``: the built scenarios, one line each."""
    from .run import load_scenario

    folders = args.application.library.scenario_folders
    found = sorted({p.stem: p for folder in folders for p in Path(folder).glob("*.ssp")}.items())
    if not found:
        print(f"no built scenarios in {', '.join(map(str, folders)) or '(no scenario folder registered)'}")
        return 0
    for name, path in found:
        scenario = load_scenario(path)
        stop = "-" if scenario.stop_ns is None else f"{scenario.stop_ns / 1e9:g} s"
        print(f"{name:20s} {scenario.description or '(no description)'}; {len(scenario.components)} components, "
              f"stop {stop}; {path}")
    return 0


def cmd_cache(args: argparse.Namespace) -> int:
    """``cache``: one line per unpacked archive (least recently used first) and the total against the bound."""
    import time

    from . import cache

    bound = cache.max_cache_bytes()
    if args.clean or args.prune:
        removed = cache.clean() if args.clean else cache.prune(bound)
        print(f"removed {len(removed)} entries ({sum(e.size for e in removed) / 1e6:.1f} MB) from {cache.cache_root()}")
    listed = cache.entries()
    for entry in listed:
        used = time.strftime("%Y-%m-%d %H:%M", time.localtime(entry.last_used))
        print(f"{entry.kind:4s} {entry.path.name}  {entry.size / 1e6:9.1f} MB  last used {used}")
    total = sum(e.size for e in listed)
    print(f"{cache.cache_root()}: {len(listed)} entries, {total / 1e6:.1f} MB of {bound / 1e6:.0f} MB "
          "(COSIM_CACHE_MAX_BYTES)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
