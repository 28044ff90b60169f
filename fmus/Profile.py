"""Profile.fmu: feed-forward UGV accelerations from moves or a table (core: cosim.fmi.profile_component)."""

from pythonfmu import Fmi2Slave

from cosim.fmi import slave as glue
from cosim.fmi.profile_component import ProfileComponent


class Profile(Fmi2Slave):
    author = "balloon-cosim"
    description = "Feed-forward UGV accelerations: the paper's rest-to-rest moves, or a table of accelerations or velocities"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.component = glue.bind(self, ProfileComponent())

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
