"""Mpc.fmu: the UGV acceleration controller (core: cosim.fmi.controller_component).

ROBOTS is the robot count this FMU is built for: fmus/build.py writes a copy of this script
with another count (and the class named for it, fmus/variants.py) for ``--robots N``.
"""

from pythonfmu import Fmi2Slave

from cosim.fmi import slave as glue
from cosim.fmi.controller_component import ControllerComponent
from cosim.fmi.slave import component_slave
from cosim.parameters import N_UGV

ROBOTS = N_UGV


@component_slave(ControllerComponent)
class Mpc(Fmi2Slave):
    """Mpc.fmu (see the module docstring)."""

    description = f"Payload controller computing the accelerations of {ROBOTS} UGVs (controller.kind selects the law)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.component = glue.bind(self, ControllerComponent(ROBOTS))
