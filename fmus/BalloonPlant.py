"""BalloonPlant.fmu: balloon + payload + the robots' tethers (core: cosim.fmi.plant_component).

ROBOTS is the robot count this FMU is built for: fmus/build.py writes a copy of this script
with another count (and the class named for it, fmus/variants.py) for ``--robots N``.
"""

from pythonfmu import Fmi2Slave

from cosim.fmi import slave as glue
from cosim.fmi.plant_component import PlantComponent
from cosim.fmi.slave import component_slave
from cosim.parameters import N_UGV

ROBOTS = N_UGV


@component_slave(PlantComponent)
class BalloonPlant(Fmi2Slave):
    """BalloonPlant.fmu (see the module docstring)."""

    description = (f"Helium balloon with suspended payload held by {ROBOTS} UGV tethers (CasADi model, RK4 "
                   "sub-steps)")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.component = glue.bind(self, PlantComponent(ROBOTS))
