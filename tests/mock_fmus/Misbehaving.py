"""Mock FMU for campaign faults: each step sleeps ``sleep_per_step`` seconds of wall time (a slow or stuck
run); at ``exit_at`` [s] of simulated time it ends its whole process at once, as a crashed worker does,
unless the file ``exit_marker`` exists (it creates the file first: the run's retry then goes through)."""

import os
import time

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real, String


class Misbehaving(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.sleep_per_step = 0.0
        self.exit_at = -1.0
        self.exit_marker = ""
        self.y = 0.0
        for name in ("sleep_per_step", "exit_at"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        self.register_variable(String("exit_marker", causality=Fmi2Causality.parameter,
                                      variability=Fmi2Variability.fixed))
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        if 0.0 <= self.exit_at <= current_time and self.exit_marker and not os.path.exists(self.exit_marker):
            open(self.exit_marker, "w").close()
            os._exit(17)
        time.sleep(self.sleep_per_step)
        self.y = current_time + step_size
        return True
