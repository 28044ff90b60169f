"""Ugv.fmu: one mecanum UGV, configuration kinematic model (core: cosim.fmi.ugv_component)."""

from pythonfmu import Fmi2Slave

from cosim.fmi import slave as glue
from cosim.fmi.ugv_component import UgvComponent
from cosim.fmi.slave import component_slave


@component_slave
class Ugv(Fmi2Slave):
    """Ugv.fmu (see the module docstring)."""

    description = "Mecanum-wheel UGV: accelerations in, pose, velocity and wheel speed references out"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.component = glue.bind(self, UgvComponent())
