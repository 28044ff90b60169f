"""BalloonPlant.fmu: balloon + payload + three robot tethers (core: cosim.fmi.plant_component)."""

from pythonfmu import Fmi2Slave

from cosim.fmi import slave as glue
from cosim.fmi.plant_component import PlantComponent
from cosim.fmi.slave import component_slave


@component_slave(PlantComponent)
class BalloonPlant(Fmi2Slave):
    """BalloonPlant.fmu (see the module docstring)."""

    description = "Helium balloon with suspended payload held by three UGV tethers (CasADi model, RK4 sub-steps)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.component = glue.bind(self, PlantComponent())
