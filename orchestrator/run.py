"""One run of a scenario into a results folder: the engine behind ``cosim run``.

Writes DIR/results.csv as the run goes and DIR/metadata.json at the end in
every case (completed, failed, interrupted), stating where the run stopped.
"""

from __future__ import annotations

import hashlib
import math
import platform
import signal
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING

from .application import ModelLibrary
from .cache import cache_root
from .errors import FmuCallError, RunTimeout, ScenarioError
from .events import EventFile, EventPlayer, check_event_targets, check_event_times, load_events
from .fmu import InstancePool
from .interrupts import Interrupted, InterruptFlag
from .checks import check_sample_periods
from .master import Simulation, initialization_refusal, load_fmus
from .outputs import RUN_FILES, claimed_folder
from .pacing import RealTimePacer
from .recording import CsvRecorder, resolve_recorded, write_json_atomically
from .scenario import Endpoint, Scenario
from .shared import parameter_record, with_parameters
from .ssp import locate_ssd, read_ssd
from .timebase import ns_to_seconds, seconds_to_ns
from .toml_scenario import load_toml_scenario
from .verdict import FinishedRun, Verdict
from .versions import installed_version

if TYPE_CHECKING:
    from .live import LivePage, LiveView


#: The statuses of a run that reached its stop time.
FINISHED = ("completed", "degraded")


@dataclass
class RunOptions:
    """What ``run`` does besides the scenario itself (``check`` refuses bad values with ScenarioError)."""

    out: Path
    stop_time: float | None = None  # [s]; default: the scenario's stop time
    events: Path | None = None
    record: list[Endpoint] | None = None  # None: every output
    record_every: int = 1  # base steps per recorded row
    overrides: dict[str, object] = field(default_factory=dict)  # 'component.parameter' -> value
    hil: dict[str, str] = field(default_factory=dict)  # component -> port: replaced by the library's hardware bridge
    real_time: float | None = None  # pace at this real-time factor; default 1.0 when hil is given
    base_step: float | None = None  # [s]; default: the scenario's base step (components with their own step keep it)
    progress: Callable[[float, float, float], None] | None = None  # (t, t_end, real-time factor)
    overwrite: bool = False  # replace an earlier run's files in ``out`` (else: refused)
    interrupt: InterruptFlag = field(default_factory=InterruptFlag)  # checked between steps
    library: ModelLibrary = field(default_factory=ModelLibrary)  # presets, FMU and scenario folders, hardware bridge
    live: bool | None = None  # serve the live view (orchestrator.live); None: on with hil
    live_page: Callable[[], LivePage] | None = None  # gives the application's page, called only when a run serves
    #                                                 one (Application.live_page; None: a table of every value)
    announce: Callable[[str], None] | None = None  # told the live view's URL once it serves
    distribution: str | None = None  # the installed package whose version metadata.json records
    wall_limit: float | None = None  # [s] of wall time after which the run ends as failed (checked between steps)
    write_results: bool = True  # False: results.csv only if the rows outgrow the recorder's memory (orchestrator.recording)
    pool: InstancePool | None = None  # instances kept between runs in this process (orchestrator.fmu.InstancePool)

    def check(self) -> None:
        """ScenarioError naming every bad option at once."""
        problems = []
        if not (isinstance(self.record_every, int) and not isinstance(self.record_every, bool) and self.record_every >= 1):
            problems.append(f"--record-every {self.record_every!r}: must be an integer >= 1 (base steps per row)")
        if self.real_time is not None and not (math.isfinite(self.real_time) and self.real_time > 0):
            problems.append(f"--real-time {self.real_time!r}: must be a finite factor > 0 (1: wall-clock speed)")
        if self.stop_time is not None and not math.isfinite(self.stop_time):
            problems.append(f"--stop-time {self.stop_time!r} s: must be a finite time")
        if self.wall_limit is not None and not (math.isfinite(self.wall_limit) and self.wall_limit > 0):
            problems.append(f"wall-time limit {self.wall_limit!r} s: must be a finite time > 0")
        if problems:
            raise ScenarioError("\n".join(problems))


@dataclass
class RunResult:
    """How a run ended: status 'completed', 'degraded' (it reached its stop time but the application's judge
    found it failed its task: ``verdict``) or 'failed'; the simulated time reached [s], wall time [s]."""

    status: str
    stopped_at: float
    wall_time: float
    metadata: dict = field(default_factory=dict)
    error: str | None = None
    verdict: Verdict = field(default_factory=Verdict)
    recorded: dict | None = None  # results.csv's columns as numpy arrays, if the recorder kept them all

    def results(self, folder: Path) -> dict:
        """The recorded columns: the recorder's copy, else results.csv read back from ``folder``."""
        from .results import recorded_or_read

        return recorded_or_read(self.recorded, folder)

    @property
    def finished(self) -> bool:
        """Whether the run reached its stop time (completed or degraded)."""
        return self.status in FINISHED


def load_scenario(path: Path, library: ModelLibrary | None = None) -> Scenario:
    """A scenario from a .toml source, a .ssp archive, a folder with SystemStructure.ssd, a .ssd,
    or a bare name found as NAME.ssp in the library's scenario folders."""
    library = library or ModelLibrary()
    path = find_scenario(Path(path), library)
    if path.suffix == ".toml":
        return load_toml_scenario(path, library)
    return read_ssd(locate_ssd(path), label=path)


def unpack_ahead(archive: Path) -> None:
    """Unpack a scenario archive and every FMU it holds into the cache of unpacked archives (orchestrator.cache),
    as its first run would: a build that calls this leaves its first run nothing to unpack."""
    from .cache import extracted

    for component in read_ssd(locate_ssd(Path(archive)), label=Path(archive)).components:
        extracted(component.fmu, "fmu")


def find_scenario(path: Path, library: ModelLibrary) -> Path:
    """``path`` itself if it exists or looks like a file; else NAME.ssp of the library's scenario folders."""
    if path.exists() or path.suffix or len(path.parts) > 1:
        return path
    for folder in library.scenario_folders:
        candidate = Path(folder) / f"{path.name}.ssp"
        if candidate.exists():
            return candidate
    known = sorted({p.stem for folder in library.scenario_folders for p in Path(folder).glob("*.ssp")})
    hint = f"known: {', '.join(known)}" if known else "none is built: run the application's build first"
    raise ScenarioError(f"scenario {str(path)!r}: no such file, and no scenario of that name ({hint})")


def with_base_step(scenario: Scenario, step: float) -> Scenario:
    """The scenario with another base step [s]; every component's own step must stay a multiple of it."""
    if not (step > 0 and step < float("inf")):
        raise ScenarioError(f"base step {step!r} s: must be a finite number > 0")
    step_ns = seconds_to_ns(step)
    for c in scenario.components:
        if c.step_ns is not None and c.step_ns % step_ns != 0:
            raise ScenarioError(f"base step {step:g} s: component {c.name!r} steps every {ns_to_seconds(c.step_ns):g} s, "
                                "which is not a multiple of it")
    return replace(scenario, base_step_ns=step_ns)


def with_hardware(scenario: Scenario, hil: dict[str, str], library: ModelLibrary) -> Scenario:
    """Replace each named component by the library's hardware bridge FMU (found beside its FMU or in
    the library's FMU folders), its port parameter set to the given port."""
    if not hil:
        return scenario
    bridge = library.hardware
    names = {c.name: c for c in scenario.components}
    unknown = sorted(set(hil) - set(names))
    if unknown:
        raise ScenarioError(f"--hil {unknown[0]}=...: no component {unknown[0]!r} (components: {sorted(names)})")
    if bridge is None:
        raise ScenarioError("--hil: this application registers no hardware bridge FMU")
    replaceable = sorted(n for n, c in names.items() if c.fmu.name in bridge.replaces)
    refused = sorted(n for n in hil if names[n].fmu.name not in bridge.replaces)
    if refused:
        c = names[refused[0]]
        raise ScenarioError(f"--hil {c.name}=...: {c.name} runs {c.fmu.name}, which {bridge.fmu} cannot stand in for "
                            f"({', '.join(bridge.replaces)}; replaceable here: {', '.join(replaceable) or 'none'})")
    components = []
    for c in scenario.components:
        if c.name in hil:
            candidates = [c.fmu.parent / bridge.fmu, *(Path(folder) / bridge.fmu for folder in library.fmu_folders)]
            found = next((p.resolve() for p in candidates if p.exists()), None)
            if found is None:
                folders = ', '.join(map(str, library.fmu_folders)) or 'the FMU folders'
                raise ScenarioError(f"--hil {c.name}: {bridge.fmu} not found beside {c.fmu.name} or in {folders} "
                                    f"({library.missing_fmu_hint})")
            c = replace(c, fmu=found, parameters={**c.parameters, bridge.port_parameter: hil[c.name]})
        components.append(c)
    return replace(scenario, components=tuple(components))


def parse_assignment(text: str) -> tuple[str, object]:
    """'controller.kind=ltv' -> ('controller.kind', 'ltv'); numbers and true/false are converted."""
    key, equals, raw = text.partition("=")
    if not equals or not key:
        raise ScenarioError(f"--set {text!r}: must read component.parameter=value")
    lowered = raw.strip().lower()
    if lowered in ("true", "false"):
        return key.strip(), lowered == "true"
    for convert in (int, float):
        try:
            return key.strip(), convert(raw)
        except ValueError:
            pass
    return key.strip(), raw


def file_checksum(path: Path) -> str:
    """sha256 of a scenario file (of its SystemStructure.ssd for a folder)."""
    digest = hashlib.sha256()
    target = path / "SystemStructure.ssd" if path.is_dir() else path
    digest.update(target.read_bytes())
    return digest.hexdigest()


def _versions(distribution: str | None) -> dict[str, str]:
    result = {"python": platform.python_version()}
    for package in ("fmpy", "numpy", *([distribution] if distribution else [])):
        result[package] = installed_version(package)
    return result


def prepare(scenario_path: Path, options: RunOptions) -> tuple[Scenario, EventFile | None, int]:
    """The scenario file as this run will execute it, its events and its end time [ns] (ScenarioError if bad)."""
    return prepare_scenario(load_scenario(scenario_path, options.library), options)


def prepare_scenario(scenario: Scenario, options: RunOptions) -> tuple[Scenario, EventFile | None, int]:
    """``scenario`` with the options' overrides, hardware and base step; its events and end time [ns]."""
    options.check()
    check_task(scenario, options.library)
    overrides = {**paced_overrides(scenario, options), **options.overrides}
    scenario = with_hardware(with_parameters(scenario, overrides), options.hil, options.library)
    if options.base_step is not None:
        scenario = with_base_step(scenario, options.base_step)
    events = load_events(options.events) if options.events else None
    end_ns = _end_time(scenario, options, events)
    if end_ns <= scenario.start_ns:
        raise ScenarioError(f"stop time {ns_to_seconds(end_ns):g} s: must be after the start time "
                            f"{ns_to_seconds(scenario.start_ns):g} s")
    if events is not None:
        check_event_times(events, scenario.start_ns, end_ns)
    return scenario, events, end_ns


def check_task(scenario: Scenario, library: ModelLibrary) -> None:
    """ScenarioError for a [task] criterion the application's judge does not know (without an application's
    judge the criteria are recorded, not judged: orchestrator.verdict.no_judge)."""
    unknown = [name for name, _ in scenario.task if name not in library.task_criteria]
    if unknown and library.task_criteria:
        known = ", ".join(library.task_criteria)
        raise ScenarioError(f"scenario {scenario.name!r}: task.{unknown[0]}: unknown criterion (known: {known})")


def is_paced(options: RunOptions) -> bool:
    """Whether the run is paced against the wall clock (--real-time, or on by default with --hil)."""
    return options.real_time is not None or bool(options.hil)


def paced_overrides(scenario: Scenario, options: RunOptions) -> dict[str, object]:
    """The library's paced_parameters for a paced run: 'component.parameter' for every component whose FMU
    declares the parameter and whose scenario entry does not set it."""
    wanted = options.library.paced_parameters
    if not wanted or not is_paced(options):
        return {}
    from fmpy import read_model_description

    found = {}
    for c in scenario.components:
        try:
            declared = {v.name for v in read_model_description(str(c.fmu)).modelVariables if v.causality == "parameter"}
        except Exception:  # noqa: BLE001 - an unreadable FMU is reported, naming it, when the run loads it
            continue
        found.update({f"{c.name}.{name}": value for name, value in wanted.items()
                      if name in declared and name not in c.parameters})
    return found


def run(scenario_path: Path, options: RunOptions) -> RunResult:
    """Run the scenario file (or built scenario's name) ``scenario_path`` into ``options.out``.

    ScenarioError (bad input, an earlier run in the folder) propagates before
    anything runs; a failing FMU gives a RunResult with status 'failed'; an
    interrupt raises Interrupted after results and metadata are written.
    """
    scenario_path = find_scenario(Path(scenario_path), options.library)
    return run_scenario(load_scenario(scenario_path, options.library), options, scenario_path)


def run_scenario(scenario: Scenario, options: RunOptions, source: Path | None = None) -> RunResult:
    """Run a Scenario (built in code or loaded) into ``options.out``, as ``run`` does; ``source``:
    the file it came from, recorded with its checksum in metadata.json."""
    scenario, events, end_ns = prepare_scenario(scenario, options)
    # loads and checks the FMUs: a refused scenario leaves the folder as it was
    sim = Simulation(scenario, load_fmus(scenario, options.library.missing_fmu_hint, options.pool), options.pool)
    descriptions = {c.name: sim.model_description(c.name) for c in scenario.components}
    if events is not None:
        check_event_targets(events, {name: {v.name: v for v in md.modelVariables} for name, md in descriptions.items()})
    check_sample_periods(scenario, descriptions, options.library.sample_parameters)
    initialize_or_refuse(sim, options.interrupt)
    try:
        resolve_recorded(sim.view, options.record)  # unknown names: before time 0, the folder untouched
    except ScenarioError:
        sim.close()
        raise
    with claimed_folder(options.out, RUN_FILES, options.overwrite) as out:
        return _Run(scenario, options, source, sim, events, end_ns, out).execute()


def initialize_or_refuse(sim: Simulation, interrupt: InterruptFlag) -> None:
    """Take every FMU through initialisation before the output folder is touched: an FMU that refuses the
    scenario's values is the user's error (ScenarioError, exit 2: orchestrator.master.initialization_refusal),
    the FMUs freed; an interrupt meanwhile is Interrupted."""
    try:
        sim.initialize_components()
    except FmuCallError as refusal:
        error = initialization_refusal(sim, refusal)
        sim.close()
        if interrupt.requested:
            raise Interrupted(interrupt.signum, "during the initialisation") from None
        raise error from None
    except BaseException:
        sim.close()
        raise


class _Run:
    """One run in its claimed folder ``out``: records, paces, serves the live view, judges and writes
    metadata.json. Call order: ``execute()`` once (it frees the FMUs); ``finish()`` writes the record (also
    from a second interrupt's handler, ``forced``)."""

    def __init__(self, scenario: Scenario, options: RunOptions, source: Path | None, sim: Simulation,
                 events: EventFile | None, end_ns: int, out: Path) -> None:
        self.scenario, self.options, self.sim, self.events, self.end_ns, self.out = (scenario, options, sim, events,
                                                                                     end_ns, out)
        factor = options.real_time if options.real_time is not None else (1.0 if is_paced(options) else None)
        self.pacer = RealTimePacer(factor, ns_to_seconds(scenario.base_step_ns)) if factor else None
        self.recorder = CsvRecorder(out / "results.csv", options.record, options.record_every,
                                    in_memory_only=not options.write_results)
        self.live = _live_view(options, self.pacer)
        self.meta = _base_metadata(scenario, source, options, end_ns, sim)
        self.started = time.perf_counter()
        self.status, self.error, self.verdict = "failed", None, Verdict()
        self.recorded: dict | None = None  # the recorder's copy of the rows, taken by finish()

    def execute(self) -> RunResult:
        """Advance to the end (or the first failure or interrupt), then write the record; Interrupted after it
        is written if the run was interrupted."""
        unregister = self.options.interrupt.on_force(self.forced)
        interrupted: Interrupted | None = None
        self._start_live_view()
        try:
            _advance(self.sim, self.recorder, self.events, self.pacer, self.end_ns, self.options, self.started)
            self.status = "completed"
        except FmuCallError as failure:
            if not self.options.interrupt.requested:
                self.error = f"{failure} (at {self._now()})"
            else:  # the signal also reached a hardware link or helper process, which then failed the step
                interrupted = Interrupted(self.options.interrupt.signum)
                self.status, self.error = "interrupted", f"{interrupted} at {self._now()}"
        except Interrupted as stop:
            self.status, self.error, interrupted = "interrupted", f"{stop} at {self._now()}", stop
        except (ScenarioError, RunTimeout) as failure:
            self.error = str(failure)
        finally:
            unregister()
            self.sim.close()
            if self.live is not None:
                self.meta["live_view_refused"] = self.live.refused  # requests refused for Host, Origin or token
            self.finish()
            if self.live is not None:
                self.live.finish(self.status)
                self.live.close()
        if interrupted is not None:
            where = f"; results up to then are in {self.out}" if self.recorder.rows_written else ""
            raise Interrupted(interrupted.signum, f"at {self._now()}{where}")
        return RunResult(self.status, ns_to_seconds(self.sim.time_ns), self.meta["wall_time"], self.meta, self.error,
                         self.verdict, self.recorded)

    def finish(self) -> dict:
        """Close the results, judge a completed run and write metadata.json; returns the record."""
        self.recorder.close()
        wall = time.perf_counter() - self.started
        simulated = ns_to_seconds(self.sim.time_ns - self.scenario.start_ns)
        self.meta.update(status=self.status, error=self.error, stopped_at=ns_to_seconds(self.sim.time_ns),
                         rows_written=self.recorder.rows_written, results_columns=1 + len(self.recorder.columns),
                         wall_time=wall, real_time_factor=simulated / wall if wall > 0 else None,
                         units=self.recorder.units, real_time=None if self.pacer is None else self.pacer.summary(),
                         hil=self.options.hil, fmu_messages=self.sim.messages.as_data())
        self.recorded = self.recorder.recorded()
        if self.status == "completed":
            self.verdict = _judged(self.options, FinishedRun(self.out, dict(self.meta), self.scenario.task_criteria,
                                                             self.recorded))
            if self.verdict.degraded:
                self.status = "degraded"
            self.meta.update(status=self.status, verdict=self.verdict.as_data())
        write_json_atomically(self.out / "metadata.json", self.meta)
        return self.meta

    def forced(self, signum: int) -> None:
        """A second interrupt: the record is written at once."""
        self.status, self.error = "interrupted", f"stopped at once by a second {signal.Signals(signum).name} at {self._now()}"
        self.finish()

    def _start_live_view(self) -> None:
        if self.live is None:
            return
        self.sim.add_observer(self.live)
        url = self.live.start()
        self.meta["live_view"] = self.live.address  # without the run's token
        if self.options.announce is not None:
            self.options.announce(url)

    def _now(self) -> str:
        return f"t = {ns_to_seconds(self.sim.time_ns):g} s"


def _judged(options: RunOptions, finished: FinishedRun) -> Verdict:
    """The application's verdict on a finished run; a judge that raises leaves the run degraded, saying why."""
    try:
        return options.library.judge(finished)
    except Exception as error:  # noqa: BLE001 - the application's code: its failure must not lose the run's record
        return Verdict((f"not judged: the application's judge failed ({type(error).__name__}: {error})",))


def _live_view(options: RunOptions, pacer: RealTimePacer | None) -> LiveView | None:
    """The live view, if this run has one (options.live, on by default with hil)."""
    wanted = options.live if options.live is not None else bool(options.hil)
    if not wanted:
        return None
    from .live import LiveView  # its server's modules only for a run that serves it

    page = None if options.live_page is None else options.live_page()
    return LiveView(page, options.interrupt, None if pacer is None else pacer.live)


def _advance(sim: Simulation, recorder: CsvRecorder, events: EventFile | None, pacer: RealTimePacer | None,
             end_ns: int, options: RunOptions, started: float) -> None:
    """Initialise and step ``sim`` to ``end_ns``, checking for an interrupt before each step."""
    interrupt = options.interrupt
    interrupt.raise_if_requested()
    sim.add_observer(recorder)
    if events is not None:
        player = EventPlayer(events)
        sim.add_manipulator(player)
    sim.initialize()
    if pacer is not None:
        pacer.start()
    start_ns = sim.scenario.start_ns
    while sim.time_ns < end_ns:
        interrupt.raise_if_requested()
        if options.wall_limit is not None and time.perf_counter() - started > options.wall_limit:
            raise RunTimeout(f"the run took longer than its wall-time limit of {options.wall_limit:g} s "
                             f"(at t = {ns_to_seconds(sim.time_ns):g} s)")
        sim.step()
        if pacer is not None:
            pacer.wait_for(ns_to_seconds(sim.time_ns - start_ns))
        if options.progress is not None:
            wall = time.perf_counter() - started
            simulated = ns_to_seconds(sim.time_ns - start_ns)
            options.progress(ns_to_seconds(sim.time_ns), ns_to_seconds(end_ns), simulated / wall if wall > 0 else 0.0)


def _end_time(scenario: Scenario, options: RunOptions, events: EventFile | None) -> int:
    if options.stop_time is not None:
        return seconds_to_ns(options.stop_time, "--stop-time")
    if scenario.stop_ns is not None:
        return scenario.stop_ns
    if events is not None and events.end_ns is not None:
        return events.end_ns
    raise ScenarioError(f"scenario {scenario.name!r} has no stop time: give --stop-time")


def _base_metadata(scenario: Scenario, path: Path | None, options: RunOptions, end_ns: int, sim: Simulation) -> dict:
    return {
        "scenario": None if path is None else str(path.resolve()),
        "scenario_sha256": None if path is None else file_checksum(path),
        "scenario_name": scenario.name,
        "events": None if options.events is None else str(Path(options.events).resolve()),
        "parameter_overrides": options.overrides,
        "parameters": parameter_record(scenario),
        "command": sys.argv,
        "versions": _versions(options.distribution),
        "algorithm": scenario.algorithm,
        "gauss_seidel_order": list(sim.order) if scenario.algorithm == "gauss-seidel" else None,
        "start_time": ns_to_seconds(scenario.start_ns),
        "stop_time": ns_to_seconds(end_ns),
        "base_step": ns_to_seconds(scenario.base_step_ns),
        "component_steps": {name: ns_to_seconds(step) for name, step in sim.steps.items()},
        "fmus": {c.name: {"file": _fmu_label(c.fmu, path), "guid": sim.model_description(c.name).guid,
                          "generation_tool": sim.model_description(c.name).generationTool}
                 for c in scenario.components},
        "warnings": list(sim.report.warnings),
    }


def _fmu_label(fmu: Path, scenario_path: Path | None) -> str:
    """Where the user finds an FMU: its file, or 'ARCHIVE.ssp!/resources/X.fmu' for one unpacked into the cache."""
    if scenario_path is None:
        return str(fmu)
    try:
        inside = Path(fmu).resolve().relative_to(cache_root().resolve() / "ssp")
    except ValueError:
        return str(fmu)
    return f"{scenario_path.resolve()}!/{Path(*inside.parts[1:]).as_posix()}"
