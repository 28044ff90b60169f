"""Mpc.fmu: the UGV acceleration controller (core: cosim.fmi.controller_component)."""

from pythonfmu import Fmi2Slave

from cosim.fmi import slave as glue
from cosim.fmi.controller_component import ControllerComponent
from cosim.fmi.slave import component_slave


@component_slave(ControllerComponent)
class Mpc(Fmi2Slave):
    """Mpc.fmu (see the module docstring)."""

    description = "Payload controller computing the three UGV accelerations (controller.kind selects the law)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.component = glue.bind(self, ControllerComponent())
