"""Mock FMU with per-channel variables for name-matching templates: outputs ch1.u .. ch3.u = n t (channel n),
inputs ch1.y .. ch3.y, and the output total = ch1.y + ch2.y + ch3.y."""

from pythonfmu import Fmi2Causality, Fmi2Slave, Real

CHANNELS = 3


class Mux(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time = 0.0
        self.inputs = [0.0] * CHANNELS
        for n in range(1, CHANNELS + 1):
            self.register_variable(Real(f"ch{n}.u", causality=Fmi2Causality.output,
                                        getter=lambda n=n: n * self.time))
            self.register_variable(Real(f"ch{n}.y", causality=Fmi2Causality.input,
                                        getter=lambda n=n: self.inputs[n - 1],
                                        setter=lambda value, n=n: self.inputs.__setitem__(n - 1, value)))
        self.register_variable(Real("total", causality=Fmi2Causality.output, getter=lambda: sum(self.inputs)))

    def do_step(self, current_time, step_size):
        self.time = current_time + step_size
        return True
