"""BalloonPlant.fmu: balloon + payload + the robots' tethers (core: cosim.fmi.plant_component).

Built for one robot count, a build parameter: ``python -m fmus.build --robots N`` puts {"robots": N} in the
FMU's resources/build.json (cosim.fmi.slave.build_parameters), which this script reads at build and at run time.
"""

from pythonfmu import Fmi2Slave

from cosim.fmi import slave as glue
from cosim.fmi.plant_component import PlantComponent
from cosim.fmi.slave import component_slave
from cosim.parameters import N_UGV


@component_slave
class BalloonPlant(Fmi2Slave):
    """BalloonPlant.fmu (see the module docstring)."""

    description = "Helium balloon with suspended payload held by UGV tethers (CasADi model, RK4 sub-steps)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.component = glue.bind(self, PlantComponent(glue.build_parameters(self).get("robots", N_UGV)))
