"""Ugv.fmu: one mecanum UGV, configuration kinematic model (core: cosim.fmi.ugv_component)."""

# pythonfmu finds the slave by the text "class Ugv(Fmi2Slave):"; the shared behaviour is ComponentSlave's.
from cosim.fmi.slave import ComponentSlave as Fmi2Slave
from cosim.fmi.ugv_component import UgvComponent


class Ugv(Fmi2Slave):
    component_class = UgvComponent
    description = "Mecanum-wheel UGV: accelerations in, pose, velocity and wheel speed references out"
