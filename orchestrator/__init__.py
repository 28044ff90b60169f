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

from importlib import import_module

#: Public name -> the module that defines it. Loaded on first use, so that importing one part of the engine
#: (the command's entry point installs its signal handlers first) does not import all of it.
_WHERE = {
    "Application": "application", "Command": "application", "HardwareBridge": "application", "MetricSet": "application",
    "ModelLibrary": "application", "RunProduct": "application",
    "FmuCallError": "errors", "OrchestratorError": "errors", "ScenarioError": "errors",
    "Simulation": "master", "Manipulable": "observation", "Manipulator": "observation", "Modifier": "observation",
    "Observable": "observation", "Observer": "observation", "pack_scenario": "packing", "read_results": "results",
    "RunOptions": "run", "RunResult": "run", "load_scenario": "run", "run": "run", "run_scenario": "run",
    "Component": "scenario", "Connection": "scenario", "Endpoint": "scenario", "Scenario": "scenario",
    "SharedParameter": "scenario", "ns_to_seconds": "timebase", "seconds_to_ns": "timebase",
}
__all__ = sorted(_WHERE)


def __getattr__(name: str):
    """The public name ``name``, imported from its module on first use (PEP 562)."""
    if name not in _WHERE:
        raise AttributeError(f"module 'orchestrator' has no attribute {name!r}")
    return getattr(import_module(f".{_WHERE[name]}", __name__), name)
