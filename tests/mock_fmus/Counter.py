"""Mock FMU: counts its steps and remembers what it saw at the start of the last one.

Outputs: steps (number of doStep calls), last_u (input u at the last step start),
t_end (end time of the last step), step_size (its size). Input u, start 0.
"""

from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class Counter(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.steps = 0.0
        self.last_u = 0.0
        self.t_end = 0.0
        self.step_size = 0.0
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        for name in ("steps", "last_u", "t_end", "step_size"):
            self.register_variable(Real(name, causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        self.steps += 1
        self.last_u = self.u
        self.t_end = current_time + step_size
        self.step_size = step_size
        return True
