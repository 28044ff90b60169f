"""BalloonPlant.fmu: balloon + payload + three robot tethers (core: cosim.fmi.plant_component)."""

# pythonfmu finds the slave by the text "class BalloonPlant(Fmi2Slave):"; the shared behaviour is ComponentSlave's.
from cosim.fmi.slave import ComponentSlave as Fmi2Slave
from cosim.fmi.plant_component import PlantComponent


class BalloonPlant(Fmi2Slave):
    component_class = PlantComponent
    description = "Helium balloon with suspended payload held by three UGV tethers (CasADi model, RK4 sub-steps)"
