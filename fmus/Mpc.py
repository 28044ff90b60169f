"""Mpc.fmu: the UGV acceleration controller (core: cosim.fmi.controller_component)."""

# pythonfmu finds the slave by the text "class Mpc(Fmi2Slave):"; the shared behaviour is ComponentSlave's.
from cosim.fmi.slave import ComponentSlave as Fmi2Slave
from cosim.fmi.controller_component import ControllerComponent


class Mpc(Fmi2Slave):
    component_class = ControllerComponent
    description = "Payload controller computing the three UGV accelerations (controller.kind selects the law)"
