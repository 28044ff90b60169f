"""Profile.fmu: feed-forward UGV accelerations from moves or a table (core: cosim.fmi.profile_component).

Built for one robot count, a build parameter: ``python -m fmus.build --robots N`` puts {"robots": N} in the
FMU's resources/build.json (cosim.fmi.slave.build_parameters), which this script reads at build and at run time.
"""

from pythonfmu import Fmi2Slave

from cosim.fmi import slave as glue
from cosim.fmi.profile_component import ProfileComponent
from cosim.fmi.slave import component_slave
from cosim.parameters import N_UGV


@component_slave
class Profile(Fmi2Slave):
    """Profile.fmu (see the module docstring)."""

    description = ("Feed-forward accelerations of the UGVs: the paper's rest-to-rest moves, or a table of accelerations or "
                   "velocities")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.component = glue.bind(self, ProfileComponent(glue.build_parameters(self).get("robots", N_UGV)))
