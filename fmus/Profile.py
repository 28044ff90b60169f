"""Profile.fmu: feed-forward UGV accelerations from moves or a table (core: cosim.fmi.profile_component).

ROBOTS is the robot count this FMU is built for: fmus/build.py writes a copy of this script
with another count (and the class named for it, fmus/variants.py) for ``--robots N``.
"""

from pythonfmu import Fmi2Slave

from cosim.fmi import slave as glue
from cosim.fmi.profile_component import ProfileComponent
from cosim.fmi.slave import component_slave
from cosim.parameters import N_UGV

ROBOTS = N_UGV


@component_slave(ProfileComponent)
class Profile(Fmi2Slave):
    """Profile.fmu (see the module docstring)."""

    description = (f"Feed-forward accelerations of {ROBOTS} UGVs: the paper's rest-to-rest moves, or a table of "
                   "accelerations or velocities")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.component = glue.bind(self, ProfileComponent(ROBOTS))
