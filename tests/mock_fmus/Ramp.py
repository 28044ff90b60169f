"""Mock FMU: output y = slope * t at the end of each step (t the FMU's own time)."""

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class Ramp(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.slope = 1.0
        self.y = 0.0
        self.register_variable(Real("slope", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        self.y = self.slope * (current_time + step_size)
        return True
