"""A generic FMI 2.0 co-simulation engine: FMUs through FMI (fmpy), never the model code.

Nothing here imports a model library: any FMI 2.0 co-simulation FMU can take a
component's place. The public API (docs/api.md):

- scenarios as plain data: Scenario, Component, Connection, Endpoint, SharedParameter;
  load_scenario (TOML, .ssp, folder, .ssd, or a built scenario's name), pack_scenario;
- runs: run / run_scenario with RunOptions -> RunResult (results.csv, metadata.json), read_results;
- the master itself: Simulation, with observers and manipulators (orchestrator.observation);
- extending the command line: Application, Command, ModelLibrary, MetricSet, HardwareBridge, and
  orchestrator.cli.main(argv, application).
"""

from .application import Application, Command, HardwareBridge, MetricSet, ModelLibrary
from .errors import FmuCallError, OrchestratorError, ScenarioError
from .master import Simulation
from .observation import Manipulable, Manipulator, Modifier, Observable, Observer
from .packing import pack_scenario
from .results import read_results
from .run import RunOptions, RunResult, load_scenario, run, run_scenario
from .scenario import Component, Connection, Endpoint, Scenario, SharedParameter
from .timebase import ns_to_seconds, seconds_to_ns

__all__ = [
    "Application", "Command", "Component", "Connection", "Endpoint", "FmuCallError", "HardwareBridge", "Manipulable",
    "Manipulator", "MetricSet", "ModelLibrary", "Modifier", "Observable", "Observer", "OrchestratorError", "RunOptions",
    "RunResult", "Scenario", "ScenarioError", "SharedParameter", "Simulation", "load_scenario", "ns_to_seconds",
    "pack_scenario", "read_results", "run", "run_scenario", "seconds_to_ns",
]
