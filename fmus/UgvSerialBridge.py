"""UgvSerialBridge.fmu: a robot over a serial link in place of Ugv.fmu (core: cosim.fmi.bridge_component)."""

from pythonfmu import Fmi2Slave

from cosim.fmi import slave as glue
from cosim.fmi.bridge_component import BridgeComponent
from cosim.fmi.slave import component_slave


@component_slave
class UgvSerialBridge(Fmi2Slave):
    """UgvSerialBridge.fmu (see the module docstring)."""

    description = "Hardware in the loop: Ugv.fmu interface served by a robot speaking the wire protocol on a serial port"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.component = glue.bind(self, BridgeComponent())
