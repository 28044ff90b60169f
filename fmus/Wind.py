"""Wind.fmu: steady wind plus seeded first-order gusts (core: cosim.fmi.wind_component)."""

from pythonfmu import Fmi2Slave

from cosim.fmi import slave as glue
from cosim.fmi.wind_component import WindComponent


class Wind(Fmi2Slave):
    author = "balloon-cosim"
    description = "Wind: a steady wind plus seeded Dryden-type first-order gusts, for the plant's wind inputs"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.component = glue.bind(self, WindComponent())

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self.component.time = start_time

    def exit_initialization_mode(self):
        glue.initialize(self, self.component)

    def do_step(self, current_time, step_size):
        return glue.step(self, self.component, current_time, step_size)

    def _get_fmu_state(self):
        return self.component.state()

    def _set_fmu_state(self, state):
        self.component.restore(state)

    def to_xml(self, model_options=dict()):
        return glue.complete_model_description(super().to_xml(model_options), self.component)
