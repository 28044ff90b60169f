"""Your own payload controller as a pythonfmu FMU, in Mpc.fmu's place (a template: copy it and change the law).

The law here is the project's baseline, a proportional-derivative law on the payload (cosim.controllers.baseline:
``baseline_command``); replace the call in ``sample`` with yours. What makes the FMU a drop-in for Mpc.fmu is
its variables, named as the robots' and the plant's outputs so that the scenario's templates wire them by name:

Inputs   payload.x/y/z [m], payload.vx/vy/vz [m/s]                 (BalloonPlant.fmu's outputs)
         ugv{i}.x/y [m], ugv{i}.vx/vy [m/s] for i = 1..ROBOTS        (each Ugv.fmu's odometry)
Outputs  ugv{i}.ax/ay [m/s2], ugv{i}.alpha [rad/s2]                  (each Ugv.fmu's command inputs)
         ref.x/y/z [m], the reference now; status, 0 ok (what the task verdict and the figures read)
Params   sample_time [s]; reference.waypoints, rows "t x y z" [s, m] held between rows; the law's gains.

Timing, as Mpc.fmu's: the controller samples at its first doStep and then every sample_time (compared with a
tolerance, so a master that accumulates t += h in floating point samples on time); the command computed in
doStep(t, h) from the inputs at t is the outputs at t + h and is held until the next sample. A bad parameter
is logged and the first doStep is refused (fmi2Discard), naming the parameter, its value and what is allowed.
"""

import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status

from cosim.controllers.baseline import BaselineGains, baseline_command
from cosim.errors import ParameterError
from cosim.reference import PAPER_WAYPOINTS, WaypointTable

#: The robots this build commands (the scenario's counts.robots must equal it).
ROBOTS = 3
#: Relative tolerance of the sample instants (of sample_time).
SAMPLE_TOLERANCE = 1e-9
GAINS = ("kp", "kd", "kz", "kdz", "kv", "a_max")
PAYLOAD = ("x", "y", "z", "vx", "vy", "vz")
ODOMETRY = ("x", "y", "vx", "vy")
COMMAND = ("ax", "ay", "alpha")


class PdController(Fmi2Slave):
    """The controller of the module docstring."""

    author = "balloon-cosim example"
    description = "a payload controller of your own (here the PD baseline) in Mpc.fmu's place"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.sample_time = 1.0
        self.waypoints = PAPER_WAYPOINTS
        defaults = BaselineGains()
        self.gains = {name: float(getattr(defaults, name)) for name in GAINS}
        self.payload = dict.fromkeys(PAYLOAD, 0.0)
        self.odometry = {(i, name): 0.0 for i in range(1, ROBOTS + 1) for name in ODOMETRY}
        self.command = np.zeros((ROBOTS, len(COMMAND)))
        self.reference = np.zeros(3)
        self.status = 0
        self.table: WaypointTable | None = None
        self.law_gains: BaselineGains | None = None
        self.problem = ""
        self.next_sample: float | None = None
        self._register()

    def _register(self) -> None:
        """Declare every variable (names and meanings: the module docstring)."""
        fixed = {"causality": Fmi2Causality.parameter, "variability": Fmi2Variability.fixed}
        self.register_variable(Real("sample_time", **fixed))
        self.register_variable(String("reference.waypoints", **fixed,
                                      getter=lambda: self.waypoints, setter=lambda v: setattr(self, "waypoints", v)))
        for name in GAINS:
            self.register_variable(Real(name, **fixed, getter=lambda n=name: self.gains[n],
                                        setter=lambda v, n=name: self.gains.__setitem__(n, v)))
        for name in PAYLOAD:
            self.register_variable(Real(f"payload.{name}", causality=Fmi2Causality.input,
                                        getter=lambda n=name: self.payload[n],
                                        setter=lambda v, n=name: self.payload.__setitem__(n, v)))
        for (i, name) in self.odometry:
            self.register_variable(Real(f"ugv{i}.{name}", causality=Fmi2Causality.input,
                                        getter=lambda k=(i, name): self.odometry[k],
                                        setter=lambda v, k=(i, name): self.odometry.__setitem__(k, v)))
        for i in range(ROBOTS):
            for k, name in enumerate(COMMAND):
                self.register_variable(Real(f"ugv{i + 1}.{name}", causality=Fmi2Causality.output,
                                            getter=lambda i=i, k=k: float(self.command[i, k])))
        for k, axis in enumerate("xyz"):
            self.register_variable(Real(f"ref.{axis}", causality=Fmi2Causality.output,
                                        getter=lambda k=k: float(self.reference[k])))
        self.register_variable(Integer("status", causality=Fmi2Causality.output, variability=Fmi2Variability.discrete,
                                       getter=lambda: self.status))

    def exit_initialization_mode(self):
        """Check the parameters; a problem is logged now and refuses the first doStep."""
        problems = [] if self.sample_time > 0 else [f"sample_time = {self.sample_time!r} s: must be > 0"]
        try:
            self.table = WaypointTable.parse(self.waypoints)
            self.law_gains = BaselineGains(**self.gains)
        except ParameterError as error:
            problems.append(str(error))
        self.problem = "; ".join(problems)
        if self.problem:
            self.log(self.problem, Fmi2Status.error)
        else:
            self.reference = self.table.at(0.0)

    def do_step(self, current_time, step_size):
        """A sample at current_time if one is due (the module docstring), else hold the outputs."""
        if self.problem:
            self.log(self.problem, Fmi2Status.error)
            return False
        self.reference = self.table.at(current_time)
        due = self.next_sample is None or current_time >= self.next_sample - SAMPLE_TOLERANCE * self.sample_time
        if due:
            self.next_sample = current_time + self.sample_time
            self.command = self.sample(self.table.at(current_time + step_size))
        return True

    def sample(self, reference: np.ndarray) -> np.ndarray:
        """The robots' accelerations (ROBOTS x 3) towards ``reference`` [m]: your law goes here."""
        payload = np.array([self.payload[name] for name in PAYLOAD])
        robots = np.array([[self.odometry[(i, name)] for name in ODOMETRY] for i in range(1, ROBOTS + 1)])
        return baseline_command(self.law_gains, reference, payload[0:3], payload[3:6], robots[:, 0:2], robots[:, 2:4])
