"""Mock FMU: steps normally until fail_at [s], then discards every step with an error log."""

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Status


class Failing(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.fail_at = 0.5
        self.y = 0.0
        self.register_variable(Real("fail_at", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        if current_time >= self.fail_at - 1e-12:
            self.log(f"mock failure: cannot step past {self.fail_at} s", Fmi2Status.error)
            return False
        self.y = current_time + step_size
        return True
