"""Mpc.fmu: the UGV acceleration controller (core: cosim.fmi.controller_component)."""

from pythonfmu import Fmi2Slave

from cosim.fmi import slave as glue
from cosim.fmi.controller_component import ControllerComponent


class Mpc(Fmi2Slave):
    author = "balloon-cosim"
    description = "Payload controller computing the three UGV accelerations (controller.kind selects the law)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.component = glue.bind(self, ControllerComponent())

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
