"""UgvSerialBridge.fmu: a robot over a serial link in place of Ugv.fmu (core: cosim.fmi.bridge_component)."""

# pythonfmu finds the slave by the text "class UgvSerialBridge(Fmi2Slave):"; the shared behaviour is ComponentSlave's.
from cosim.fmi.slave import ComponentSlave as Fmi2Slave
from cosim.fmi.bridge_component import BridgeComponent


class UgvSerialBridge(Fmi2Slave):
    component_class = BridgeComponent
    description = "Hardware in the loop: Ugv.fmu interface served by a robot speaking the wire protocol on a serial port"
