"""Wind.fmu: steady wind plus seeded first-order gusts (core: cosim.fmi.wind_component)."""

from pythonfmu import Fmi2Slave

from cosim.fmi import slave as glue
from cosim.fmi.wind_component import WindComponent
from cosim.fmi.slave import component_slave


@component_slave
class Wind(Fmi2Slave):
    """Wind.fmu (see the module docstring)."""

    description = "Wind: a steady wind plus seeded Dryden-type first-order gusts, for the plant's wind inputs"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.component = glue.bind(self, WindComponent())
