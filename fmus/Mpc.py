"""Mpc.fmu: the UGV acceleration controller (core: cosim.fmi.controller_component).

Built for one robot count, a build parameter: ``python -m fmus.build --robots N`` puts {"robots": N} in the
FMU's resources/build.json (cosim.fmi.slave.build_parameters), which this script reads at build and at run time.
Its MPC's model code is compiled by the build into resources/compiled (cosim.fmi.controller_component.
compile_model_code): a run compiles nothing.
"""

from pathlib import Path

from pythonfmu import Fmi2Slave

from cosim.fmi import slave as glue
from cosim.fmi.controller_component import COMPILED_FOLDER, ControllerComponent
from cosim.fmi.slave import component_slave
from cosim.parameters import N_UGV


@component_slave
class Mpc(Fmi2Slave):
    """Mpc.fmu (see the module docstring)."""

    description = "Payload controller computing the accelerations of the UGVs (controller.kind selects the law)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        compiled = () if self.resources is None else (Path(self.resources) / COMPILED_FOLDER,)  # made by fmus/build.py
        self.component = glue.bind(self, ControllerComponent(glue.build_parameters(self).get("robots", N_UGV), compiled))
