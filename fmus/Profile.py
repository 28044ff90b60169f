"""Profile.fmu: feed-forward UGV accelerations from moves or a table (core: cosim.fmi.profile_component)."""

from pythonfmu import Fmi2Slave

from cosim.fmi import slave as glue
from cosim.fmi.profile_component import ProfileComponent
from cosim.fmi.slave import component_slave


@component_slave(ProfileComponent)
class Profile(Fmi2Slave):
    """Profile.fmu (see the module docstring)."""

    description = "Feed-forward UGV accelerations: the paper's rest-to-rest moves, or a table of accelerations or velocities"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.component = glue.bind(self, ProfileComponent())
