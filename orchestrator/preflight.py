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

from .checks import check_scenario
from .errors import FmuCallError, ScenarioError
from .events import check_event_targets
from .master import Simulation, load_fmus
from .run import RunOptions, prepare


@dataclass(frozen=True)
class PreflightReport:
    """What a valid scenario looks like: its size and the warnings (algebraic loops; what the FMUs warned of
    during the dry initialisation)."""

    components: int
    connections: int
    warnings: tuple[str, ...]


def preflight(scenario_path: Path, options: RunOptions, initialize: bool = True) -> PreflightReport:
    """Raise ScenarioError (or FmuCallError from the dry initialisation) for anything a run would refuse."""
    scenario, events, _end_ns = prepare(Path(scenario_path), options)
    fmus = load_fmus(scenario)
    report = check_scenario(scenario, {c.name: fmus[c.name].model_description for c in scenario.components})
    if events is not None:
        check_event_targets(events, {c.name: fmus[c.name].variables for c in scenario.components})
    warnings = report.warnings
    if initialize:
        options.interrupt.raise_if_requested()
        sim = Simulation(scenario, fmus)
        try:
            sim.initialize()
        except FmuCallError as refusal:
            raise ScenarioError(f"the dry initialisation failed: {refusal}") from None
        finally:
            sim.close()
        warnings += tuple(f"{g['component']} (initialisation): {g['message']}" for g in sim.messages.as_data()
                          if g["status"] == "warning")
    return PreflightReport(len(scenario.components), len(scenario.connections), warnings)
