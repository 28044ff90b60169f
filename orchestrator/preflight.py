"""``cosim validate``: everything ``cosim run`` would refuse before time 0, found without running.

The checks, in the order a run meets them: the options (stop time, record
interval, real-time factor), the scenario file, parameter overrides, the base
step, the events (file, times inside the run, targets and value types), the
connections, types, units and parameter values against each FMU's declared
ranges, and finally a dry initialisation: every FMU instantiated and taken
through initialisation mode (which catches what only the FMU can judge, such
as a start without a static equilibrium), then terminated, without a step.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from .checks import check_sample_periods, check_scenario
from .events import check_event_targets
from .master import Simulation, load_fmus
from .run import RunOptions, initialize_or_refuse, prepare


@dataclass(frozen=True)
class PreflightReport:
    """What a valid scenario looks like: its size and the warnings (algebraic loops; what the FMUs warned of
    during the dry initialisation)."""

    components: int
    connections: int
    warnings: tuple[str, ...]


#: validate warns when a run would write more results than this [bytes].
RESULTS_WARNING_BYTES = 1e9
#: Bytes per results.csv cell: a float's repr and its comma (a measured average).
BYTES_PER_CELL = 20


def results_size_warnings(scenario, descriptions: dict, options: RunOptions, end_ns: int) -> tuple[str, ...]:
    """A warning stating the results' size when the run would write more than RESULTS_WARNING_BYTES."""
    recorded = len(options.record) if options.record else sum(
        v.causality == "output" for md in descriptions.values() for v in md.modelVariables)
    rows = (end_ns - scenario.start_ns) // scenario.base_step_ns // max(1, options.record_every) + 1
    size = rows * (1 + recorded) * BYTES_PER_CELL
    if size <= RESULTS_WARNING_BYTES:
        return ()
    return (f"the run would write about {size / 1e9:.3g} GB of results ({rows:.3g} rows of {1 + recorded} columns; "
            f"warned above {RESULTS_WARNING_BYTES / 1e9:g} GB): record fewer variables (--record) or rows "
            "(--record-every), or shorten the run",)


def preflight(scenario_path: Path, options: RunOptions, initialize: bool = True) -> PreflightReport:
    """Raise ScenarioError (or FmuCallError from the dry initialisation) for anything a run would refuse."""
    scenario, events, _end_ns = prepare(Path(scenario_path), options)
    fmus = load_fmus(scenario, options.library.missing_fmu_hint)
    report = check_scenario(scenario, {c.name: fmus[c.name].model_description for c in scenario.components})
    if events is not None:
        check_event_targets(events, {c.name: fmus[c.name].variables for c in scenario.components})
    warnings = report.warnings
    descriptions = {c.name: fmus[c.name].model_description for c in scenario.components}
    check_sample_periods(scenario, descriptions, options.library.sample_parameters)
    warnings += results_size_warnings(scenario, descriptions, options, _end_ns)
    if initialize:
        options.interrupt.raise_if_requested()
        sim = Simulation(scenario, fmus)
        initialize_or_refuse(sim, options.interrupt)
        sim.close()
        warnings += tuple(f"{g['component']} (initialisation): {g['message']}" for g in sim.messages.as_data()
                          if g["status"] == "warning")
    return PreflightReport(len(scenario.components), len(scenario.connections), warnings)
