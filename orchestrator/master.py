"""The master algorithm: fixed-step Jacobi or Gauss-Seidel, multi-rate, integer-nanosecond time.

Call order (as libcosim's execution):

    sim = Simulation(scenario)            # loads the FMUs, checks the scenario (ScenarioError)
    sim.add_observer(o); sim.add_manipulator(m)
    sim.initialize()                      # parameters, start values, initialisation mode
    while sim.time_ns < end: sim.step()   # one base step
    sim.close()

In each base step starting at t, every component whose communication step
divides t is "due". Jacobi: all due components get their inputs from the
connected outputs as last published, then all step; a component's outputs are
published when its own step ends in simulated time (a 1 s controller stepped
at t publishes at t + 1 s), which is libcosim's fixed-step semantics, so both
give the same results. Gauss-Seidel: due components step one after another in
the given order, each getting the outputs of those before it in the same step. Manipulators run before the inputs are set
(``step_commencing``); observers after the step (``step_complete``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

from .checks import CheckReport, check_scenario
from .errors import FmuCallError, ScenarioError
from .fmu import Fmu, FmuInstance
from .scenario import Endpoint, Scenario
from .timebase import ns_to_seconds


class Observer(Protocol):
    def simulation_initialized(self, sim: "Simulation") -> None: ...
    def step_complete(self, sim: "Simulation") -> None: ...


class Manipulator(Protocol):
    def step_commencing(self, sim: "Simulation") -> None: ...


@dataclass
class Modifier:
    """An override (value replaces) or bias (value is added) on a component input."""

    action: str
    value: Any
    original: Any = None  # value of an unconnected input before the modifier began


class _Port:
    """A compiled connection: where a value is read and where it is written."""

    __slots__ = ("source", "source_ref", "target", "target_ref", "kind", "target_name", "endpoint")

    def __init__(self, source: str, source_ref: int, target: str, target_ref: int, kind: str, target_name: str):
        self.source, self.source_ref = source, source_ref
        self.target, self.target_ref = target, target_ref
        self.kind, self.target_name = kind, target_name
        self.endpoint = Endpoint(target, target_name)


class Simulation:
    """One co-simulation run of a scenario (see the module docstring for the call order)."""

    def __init__(self, scenario: Scenario, fmus: dict[str, Fmu] | None = None):
        self.scenario = scenario
        self._fmus = fmus if fmus is not None else load_fmus(scenario)
        descriptions = {c.name: self._fmus[c.name].model_description for c in scenario.components}
        self.report: CheckReport = check_scenario(scenario, descriptions)
        self.instances: dict[str, FmuInstance] = {}
        self.time_ns = scenario.start_ns
        self.steps = {c.name: scenario.step_of(c.name) for c in scenario.components}
        self.order = self.report.gauss_seidel_order or tuple(c.name for c in scenario.components)
        self.modifiers: dict[Endpoint, Modifier] = {}
        self._observers: list[Observer] = []
        self._manipulators: list[Manipulator] = []
        self._values: dict[tuple[str, int], Any] = {}
        self._inputs_by_target: dict[str, list[_Port]] = {}
        self._reads_by_source: dict[str, dict[str, list[int]]] = {}
        self._real_readers: dict[str, Any] = {}
        self._real_writers: dict[str, Any] = {}
        self._real_ports: dict[str, list[_Port]] = {}
        self._initialized = False

    def model_description(self, component: str) -> Any:
        """The fmpy ModelDescription of a component's FMU."""
        return self._fmus[component].model_description

    # -- configuration ---------------------------------------------------------------------
    def add_observer(self, observer: Observer) -> None:
        self._observers.append(observer)

    def add_manipulator(self, manipulator: Manipulator) -> None:
        self._manipulators.append(manipulator)

    # -- life cycle ------------------------------------------------------------------------
    def initialize(self) -> None:
        """Instantiate, apply parameters, run initialisation mode with the connections settled."""
        start = ns_to_seconds(self.scenario.start_ns)
        stop = None if self.scenario.stop_ns is None else ns_to_seconds(self.scenario.stop_ns)
        for component in self.scenario.components:
            instance = self._fmus[component.name].instantiate(component.name)
            self.instances[component.name] = instance
            instance.set_values(component.parameters)
            instance.setup_experiment(start, stop)
        self._compile_connections()
        for instance in self.instances.values():
            instance.enter_initialization_mode()
        for _ in range(2):  # settle values through chains of connections
            self._read_outputs(self.instances)
            for name in self.instances:
                self._write_inputs(name)
        for instance in self.instances.values():
            instance.exit_initialization_mode()
        self._read_outputs(self.instances)
        self._initialized = True
        for observer in self._observers:
            observer.simulation_initialized(self)

    def step(self) -> None:
        """Advance by one base step (raises FmuCallError naming the component and the time)."""
        if not self._initialized:
            raise ScenarioError("Simulation.step() called before initialize()")
        t = self.time_ns
        for manipulator in self._manipulators:
            manipulator.step_commencing(self)
        due = [name for name in self.order if (t - self.scenario.start_ns) % self.steps[name] == 0]
        if self.scenario.algorithm == "gauss-seidel":
            for name in due:
                self._write_inputs(name)
                self._do_step(name, t)
                self._read_outputs([name])
        else:
            for name in due:
                self._write_inputs(name)
            for name in due:
                self._do_step(name, t)
        self.time_ns = t + self.scenario.base_step_ns
        if self.scenario.algorithm == "jacobi":
            elapsed = self.time_ns - self.scenario.start_ns
            self._read_outputs([name for name in self.order if elapsed % self.steps[name] == 0])
        for observer in self._observers:
            observer.step_complete(self)

    def close(self) -> None:
        """Terminate and free every instance (also after a failure), then delete the extracted FMUs."""
        for instance in self.instances.values():
            try:
                if self._initialized:
                    instance.terminate()
            except FmuCallError:
                pass
            instance.free()
        for fmu in {id(f): f for f in self._fmus.values()}.values():
            fmu.cleanup()
        self.instances = {}

    # -- values ----------------------------------------------------------------------------
    def get(self, component: str, variable: str) -> Any:
        """Current value of any variable of an initialised component."""
        return self.instances[component].get_values([variable])[variable]

    def set_modifier(self, endpoint: Endpoint, modifier: Modifier | None) -> None:
        """Start (or with None, end) an override/bias on an input."""
        instance = self.instances[endpoint.component]
        connected = any(p.target_name == endpoint.variable for p in self._inputs_by_target.get(endpoint.component, []))
        previous = self.modifiers.pop(endpoint, None)
        if modifier is None:
            if previous is not None and not connected:
                instance.set_values({endpoint.variable: previous.original})
            return
        if not connected:
            modifier.original = previous.original if previous else instance.get_values([endpoint.variable])[endpoint.variable]
            value = modifier.value if modifier.action == "override" else modifier.original + modifier.value
            instance.set_values({endpoint.variable: value})
        self.modifiers[endpoint] = modifier

    # -- internals -------------------------------------------------------------------------
    def _compile_connections(self) -> None:
        for c in self.scenario.connections:
            source = self.instances[c.source.component]
            target = self.instances[c.target.component]
            kind = source.variables[c.source.variable].type
            port = _Port(c.source.component, source.value_reference(c.source.variable),
                         c.target.component, target.value_reference(c.target.variable), kind, c.target.variable)
            self._inputs_by_target.setdefault(c.target.component, []).append(port)
            reads = self._reads_by_source.setdefault(c.source.component, {})
            if port.source_ref not in reads.setdefault(kind, []):
                reads[kind].append(port.source_ref)
        self._real_readers = {name: self.instances[name].real_block(kinds["Real"])
                              for name, kinds in self._reads_by_source.items() if "Real" in kinds}
        self._real_ports = {name: [p for p in ports if p.kind == "Real"] for name, ports in self._inputs_by_target.items()}
        self._real_writers = {name: self.instances[name].real_block([p.target_ref for p in ports])
                              for name, ports in self._real_ports.items()}

    def _read_outputs(self, names) -> None:
        for name in names:
            instance = self.instances[name]
            for kind, refs in self._reads_by_source.get(name, {}).items():
                if kind == "Real":
                    values = self._real_readers[name].get()
                elif kind == "Integer":
                    values = instance.get_integer(refs)
                else:
                    variables = {instance.variables[n].valueReference: n for n in instance.variables}
                    got = instance.get_values([variables[r] for r in refs])
                    values = list(got.values())
                for ref, value in zip(refs, values):
                    self._values[(name, ref)] = value

    def _write_inputs(self, name: str) -> None:
        ports = self._inputs_by_target.get(name)
        if not ports:
            return
        instance = self.instances[name]
        reals: list[Any] = []
        others: dict[str, Any] = {}
        complete = True
        for port in ports:
            value = self._values.get((port.source, port.source_ref))
            if value is not None and self.modifiers:
                modifier = self.modifiers.get(port.endpoint)
                if modifier is not None:
                    value = modifier.value if modifier.action == "override" else value + modifier.value
            if port.kind == "Real":
                reals.append(value)
                complete = complete and value is not None
            elif value is not None:
                others[port.target_name] = value
        if reals and complete:
            self._real_writers[name].set(reals)
        elif reals:  # before every source has published: the values known so far
            known = [(port.target_ref, v) for port, v in zip(self._real_ports[name], reals) if v is not None]
            if known:
                instance.set_real([r for r, _ in known], [v for _, v in known])
        if others:
            instance.set_values(others)

    def _do_step(self, name: str, t: int) -> None:
        self.instances[name].do_step(ns_to_seconds(t), ns_to_seconds(self.steps[name]))


def load_fmus(scenario: Scenario) -> dict[str, Fmu]:
    """One Fmu per distinct file, shared by the components that use it."""
    missing = sorted({str(c.fmu) for c in scenario.components if not c.fmu.exists()})
    if missing:
        raise ScenarioError(f"scenario {scenario.name!r}: FMU file(s) not found: {', '.join(missing)} (run `cosim build`)")
    by_file: dict[str, Fmu] = {}
    result = {}
    for c in scenario.components:
        key = str(c.fmu)
        if key not in by_file:
            by_file[key] = Fmu(c.fmu)
        result[c.name] = by_file[key]
    return result
