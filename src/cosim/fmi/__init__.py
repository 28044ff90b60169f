"""The FMUs' variables (the names are a contract), Mpc.fmu's core and the glue to pythonfmu.

The native FMUs (fmus/native) are generated from ``*_variables`` and the model's CasADi
Functions. Mpc.fmu's core is a component (``controller_component``): it holds named values
(parameters, inputs, outputs), validates its parameters when initialised, advances in
``step`` and saves its whole state; the slave class in ``fmus/Mpc.py`` binds it to pythonfmu.

Every submodule is imported here on purpose: all Python FMUs in one process
share one interpreter, so the first FMU to import ``cosim`` provides it to the
others; importing everything at once means no later import depends on that
first FMU's (possibly already deleted) extraction folder.
"""

from . import (  # noqa: F401
    bridge_variables,
    component,
    controller_component,
    plant_variables,
    profile_variables,
    slave,
    ugv_variables,
    variables,
    wind_variables,
)
