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
the given order, each getting the outputs of those before it in the same step.

The parts, as in libcosim: ``Simulation`` (the execution: time, life cycle,
observers and manipulators) drives an algorithm (``Jacobi`` or
``GaussSeidel``, chosen by the scenario) over an ``Exchange`` (the compiled
connections and the last published outputs). Observers and manipulators see
the run only through orchestrator.observation's Observable and Manipulable:
manipulators run before the inputs are set (``step_commencing``), observers
after the step (``step_complete``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from .algorithms import ALGORITHM_TYPES, Algorithm
from .checks import CheckReport, check_scenario
from .errors import FmuCallError, ScenarioError
from .fmu import Fmu, FmuInstance, InstancePool, LogMessage
from .messages import MessageLog
from .observation import Manipulable, Manipulator, Modifier, Observer
from .scenario import Endpoint, Scenario
from .timebase import ns_to_seconds
from .values import ValueBlock


class Exchange:
    """The compiled connections: where each input's value is read, and the outputs as last published."""

    def __init__(self, scenario: Scenario, instances: Mapping[str, FmuInstance]):
        self._instances = instances
        self.modifiers: dict[Endpoint, Modifier] = {}
        outputs: dict[str, list[str]] = {}  # component -> its connected outputs, in order
        for c in scenario.connections:
            names = outputs.setdefault(c.source.component, [])
            if c.source.variable not in names:
                names.append(c.source.variable)
        self._outputs = {name: ValueBlock(instances[name], [instances[name].variables[v] for v in names])
                         for name, names in outputs.items()}
        self._published: dict[str, list[Any] | None] = dict.fromkeys(outputs)
        wiring: dict[str, list[tuple[str, int, Endpoint]]] = {}  # target -> (source, position, input)
        for c in scenario.connections:
            position = outputs[c.source.component].index(c.source.variable)
            wiring.setdefault(c.target.component, []).append((c.source.component, position, c.target))
        self._inputs = {name: (sources, ValueBlock(instances[name], [instances[name].variables[t.variable]
                                                                      for _, _, t in sources]))
                        for name, sources in wiring.items()}
        self.connected_inputs = frozenset(t for sources, _ in self._inputs.values() for _, _, t in sources)

    def publish(self, names: Sequence[str]) -> None:
        """Read the connected outputs of these components (their values as inputs see them from now on)."""
        for name in names:
            block = self._outputs.get(name)
            if block is not None:
                self._published[name] = block.read()

    def deliver(self, name: str) -> None:
        """Set the connected inputs of one component from the published outputs, with any modifiers."""
        entry = self._inputs.get(name)
        if entry is None:
            return
        sources, block = entry
        published = self._published
        values = [None if published[source] is None else published[source][k] for source, k, _ in sources]
        if self.modifiers:
            values = [self._modified(target, v) for (_, _, target), v in zip(sources, values)]
        if None not in values:
            block.write(values)
            return
        known = {t.variable: v for (_, _, t), v in zip(sources, values) if v is not None}  # before all published
        if known:
            self._instances[name].set_values(known)

    def _modified(self, target: Endpoint, value: Any) -> Any:
        modifier = self.modifiers.get(target)
        return value if modifier is None or value is None else modifier.apply(value)


class Simulation:
    """One co-simulation run of a scenario (see the module docstring for the call order)."""

    def __init__(self, scenario: Scenario, fmus: dict[str, Fmu] | None = None, pool: InstancePool | None = None):
        self.scenario = scenario
        self._pool = pool  # where instances come from and go back to (None: instantiated and freed here)
        self._fmus = fmus if fmus is not None else load_fmus(scenario, pool=pool)
        descriptions = {c.name: self._fmus[c.name].model_description for c in scenario.components}
        self.report: CheckReport = check_scenario(scenario, descriptions)
        self.instances: dict[str, FmuInstance] = {}
        self.time_ns = scenario.start_ns
        self.step_number = 0
        self.steps = {c.name: scenario.step_of(c.name) for c in scenario.components}
        self.order = self.report.gauss_seidel_order or tuple(c.name for c in scenario.components)
        self._schedule = tuple((name, self.steps[name]) for name in self.order)  # (component, step [ns]) in order
        self._step_seconds = {name: ns_to_seconds(step) for name, step in self.steps.items()}
        self._now_seconds = 0.0  # the base step's start [s], for _do_step
        self.algorithm: Algorithm = ALGORITHM_TYPES[scenario.algorithm]()
        self._exchange: Exchange | None = None
        self._observers: list[Observer] = []
        self._manipulators: list[Manipulator] = []
        self._view = SimulationView(self)
        self._initialized = False
        self._failed = False  # an FMU call failed: the instances are not given back to a pool
        self.messages = MessageLog()  # what the FMUs logged at warning level or above, with the time

    def model_description(self, component: str) -> Any:
        """The fmpy ModelDescription of a component's FMU."""
        return self._fmus[component].model_description

    # -- configuration ---------------------------------------------------------------------
    @property
    def view(self) -> "SimulationView":
        """What observers see of this simulation (its variables once the components are instantiated)."""
        return self._view

    def add_observer(self, observer: Observer) -> None:
        """Observe the run from the next initialisation or step on."""
        self._observers.append(observer)

    def add_manipulator(self, manipulator: Manipulator) -> None:
        """Let ``manipulator`` change inputs before every step."""
        self._manipulators.append(manipulator)

    def _keep_message(self, message: LogMessage) -> None:
        self.messages.add(message, ns_to_seconds(self.time_ns))

    # -- life cycle ------------------------------------------------------------------------
    def initialize(self) -> None:
        """initialize_components (unless done), then tell the observers: the simulation stands at its start."""
        if self._exchange is None:
            self.initialize_components()
        self._initialized = True
        for observer in self._observers:
            observer.simulation_initialized(self._view)

    def initialize_components(self) -> None:
        """Instantiate, apply parameters, run initialisation mode with the connections settled (FmuCallError
        naming the component that refused; ``initialization_refusal`` makes it the user's error)."""
        start = ns_to_seconds(self.scenario.start_ns)
        stop = None if self.scenario.stop_ns is None else ns_to_seconds(self.scenario.stop_ns)
        for component in self.scenario.components:
            fmu = self._fmus[component.name]
            instance = (fmu.instantiate(component.name, self._keep_message) if self._pool is None
                        else self._pool.take(fmu, component.name, self._keep_message))
            self.instances[component.name] = instance
            instance.set_values(component.parameters)
            instance.setup_experiment(start, stop)
        self._exchange = Exchange(self.scenario, self.instances)
        for instance in self.instances.values():
            instance.enter_initialization_mode()
        for _ in range(2):  # settle values through chains of connections
            self._exchange.publish(list(self.instances))
            for name in self.instances:
                self._exchange.deliver(name)
        for instance in self.instances.values():
            instance.exit_initialization_mode()
        self._exchange.publish(list(self.instances))

    def first_error(self) -> tuple[str, str] | None:
        """(component, text) of the first error-level message any FMU logged (None if none did)."""
        for group in self.messages.as_data():
            if group["status"] in ("error", "fatal"):
                return group["component"], group["message"]
        return None

    def step(self) -> None:
        """Advance by one base step (raises FmuCallError naming the component and the time)."""
        if not self._initialized:
            raise ScenarioError("Simulation.step() called before initialize()")
        try:
            self._step()
        except FmuCallError:
            self._failed = True
            raise

    def _step(self) -> None:
        t = self.time_ns
        for manipulator in self._manipulators:
            manipulator.step_commencing(self._view)
        start = self.scenario.start_ns
        self._now_seconds = ns_to_seconds(t)
        self.algorithm.step(self._components_at(t - start), self._exchange, self._do_step)
        self.time_ns = t + self.scenario.base_step_ns
        self.step_number += 1
        self._exchange.publish(self.algorithm.publish_after(self._components_at(self.time_ns - start)))
        for observer in self._observers:
            observer.step_complete(self._view)

    def _components_at(self, elapsed_ns: int) -> list[str]:
        """The components whose communication steps divide ``elapsed_ns`` (due to step, or ending one), in order."""
        return [name for name, step in self._schedule if elapsed_ns % step == 0]

    def _do_step(self, name: str) -> None:
        """fmi2DoStep of one component over its communication step from the base step's start."""
        self.instances[name].do_step(self._now_seconds, self._step_seconds[name])

    def close(self) -> None:
        """Terminate and free every instance (also after a failure), then delete the extracted FMUs; with a pool,
        the instances of a run whose every call succeeded go back to it instead."""
        terminated = True
        for instance in self.instances.values():
            try:
                if self._initialized:
                    instance.terminate()
            except FmuCallError:
                terminated = False
        reusable = self._initialized and terminated and not self._failed
        for instance in self.instances.values():
            if self._pool is None:
                instance.free()
            else:
                self._pool.give_back(instance, reusable)
        for fmu in {id(f): f for f in self._fmus.values()}.values():
            fmu.cleanup()
        self.instances = {}

    # -- values ----------------------------------------------------------------------------
    def get(self, component: str, variable: str) -> Any:
        """Current value of any variable of an initialised component."""
        return self.instances[component].get_values([variable])[variable]

    @property
    def modifiers(self) -> Mapping[Endpoint, Modifier]:
        """The active overrides and biases, by input."""
        return {} if self._exchange is None else dict(self._exchange.modifiers)

    def set_modifier(self, endpoint: Endpoint, modifier: Modifier | None) -> None:
        """Start (or with None, end) an override/bias on an input of an initialised component."""
        instance = self.instances[endpoint.component]
        modifiers = self._exchange.modifiers
        connected = endpoint in self._exchange.connected_inputs
        previous = modifiers.pop(endpoint, None)
        if modifier is None:
            if previous is not None and not connected:
                instance.set_values({endpoint.variable: previous.original})
            return
        if not connected:  # nothing delivers it each step: set it now, and put the original back at the end
            modifier.original = previous.original if previous else instance.get_values([endpoint.variable])[endpoint.variable]
            instance.set_values({endpoint.variable: modifier.apply(modifier.original)})
        modifiers[endpoint] = modifier


class SimulationView(Manipulable):
    """The Observable / Manipulable that observers and manipulators get instead of the Simulation."""

    def __init__(self, simulation: Simulation):
        self._simulation = simulation

    @property
    def time_ns(self) -> int:
        """Current simulated time [ns]."""
        return self._simulation.time_ns

    @property
    def step_number(self) -> int:
        """Base steps completed."""
        return self._simulation.step_number

    def components(self) -> tuple[str, ...]:
        """Component names, in the scenario's order."""
        return tuple(c.name for c in self._simulation.scenario.components)

    def variables(self, component: str) -> Mapping[str, Any]:
        """Variable name -> ScalarVariable of one component."""
        return self._simulation.instances[component].variables

    def reader(self, endpoints: Sequence[Endpoint]) -> "EndpointReader":
        """A reader of these endpoints (any components, any types), in order."""
        return EndpointReader(self._simulation.instances, endpoints)

    def set_modifier(self, endpoint: Endpoint, modifier: Modifier | None) -> None:
        """Start (or with None, end) an override/bias on an input."""
        self._simulation.set_modifier(endpoint, modifier)


class EndpointReader:
    """Values of a fixed list of endpoints, read per component through a ValueBlock."""

    def __init__(self, instances: Mapping[str, FmuInstance], endpoints: Sequence[Endpoint]):
        self.endpoints = tuple(endpoints)
        positions: dict[str, list[int]] = {}
        for k, endpoint in enumerate(self.endpoints):
            positions.setdefault(endpoint.component, []).append(k)
        self._blocks = [(ks, ValueBlock(instances[c], [instances[c].variables[self.endpoints[k].variable] for k in ks]))
                        for c, ks in positions.items()]
        #: Each component's endpoints together and in order (every output, as the recorder takes them by default):
        #: the values are the blocks' values one after the other.
        self._in_order = [k for ks, _ in self._blocks for k in ks] == list(range(len(self.endpoints)))

    def read(self) -> list[Any]:
        """Current values, one per endpoint."""
        if self._in_order:
            values: list[Any] = []
            for _, block in self._blocks:
                values += block.read()
            return values
        values = [None] * len(self.endpoints)
        for ks, block in self._blocks:
            for k, value in zip(ks, block.read()):
                values[k] = value
        return values


def initialization_refusal(sim: Simulation, refusal: FmuCallError) -> ScenarioError:
    """An FMU that refused to initialise refused the scenario's values (nothing has run yet): a user's error
    (exit 2) that names the first error any FMU logged (where the refused value is named; a later component
    may fail only because of it), then the call that failed."""
    first = sim.first_error()
    if first is None:
        cause = str(refusal)
    else:
        component, text = first
        named = text if text.startswith(f"{component}:") else f"{component}: {text}"
        call = f"{refusal.function} returned {refusal.status}"
        cause = f"{named} ({call})" if component == refusal.instance else f"{named} (then {refusal.instance}: {call})"
    return ScenarioError(f"refused at initialisation, before time 0: {cause}")


def load_fmus(scenario: Scenario, missing_hint: str = "build it first", pool: InstancePool | None = None
              ) -> dict[str, Fmu]:
    """One Fmu per distinct file, shared by the components that use it (the pool's, if given); ``missing_hint``:
    what the user does about a missing file (ModelLibrary.missing_fmu_hint)."""
    missing = sorted({str(c.fmu) for c in scenario.components if not c.fmu.exists()})
    if missing:
        raise ScenarioError(f"scenario {scenario.name!r}: FMU file(s) not found: {', '.join(missing)} ({missing_hint})")
    by_file: dict[str, Fmu] = {}
    result = {}
    for c in scenario.components:
        key = str(c.fmu)
        if key not in by_file:
            by_file[key] = Fmu(c.fmu) if pool is None else pool.fmu(c.fmu)
        result[c.name] = by_file[key]
    return result
