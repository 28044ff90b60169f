"""FMI-independent cores of the FMUs (components) and the glue to pythonfmu.

A component holds named values (parameters, inputs, outputs), validates its
parameters when initialised, advances in ``step`` and saves its whole state.
The thin slave classes in ``fmus/`` bind one component each to pythonfmu.

Every submodule is imported here on purpose: all Python FMUs in one process
share one interpreter, so the first FMU to import ``cosim`` provides it to the
others; importing everything at once means no later import depends on that
first FMU's (possibly already deleted) extraction folder.
"""

from . import (  # noqa: F401
    bridge_variables,
    component,
    controller_component,
    plant_component,
    profile_component,
    slave,
    ugv_component,
    variables,
    wind_component,
)
