"""Named parameter sets of the model library, for scenarios (``[shared] preset = "mars"``).

A preset is a PlantParams; a scenario receives it as the values of the FMU
parameters the plant and the controller's prediction model share (env.*,
balloon.*, payload.mass/tether_length/diameter/drag_coefficient,
tether.length/stiffness/attach_elevation/azimuth_offset), bound to both, so the two can
never describe different balloons unless a run asks for it
(``--set plant.balloon.mass=...``).
"""

from __future__ import annotations

from collections.abc import Callable

from .errors import ParameterError
from .parameters import PlantParams, mars_plant

#: Preset name -> the plant it describes.
PRESETS: dict[str, Callable[[], PlantParams]] = {
    "earth": PlantParams,  # the paper's laboratory: cosim.parameters defaults
    "mars": mars_plant,  # Mars atmosphere, 10 m Mylar balloon, 12 m tethers, 2 m payload tether
}


def preset_values(name: str) -> dict[str, object]:
    """FMU parameter name -> value of preset ``name``, for the parameters the plant and the MPC model share."""
    from .fmi.controller_component import model_parameter_variables

    if name not in PRESETS:
        raise ParameterError([f"preset {name!r}: unknown, allowed: {', '.join(sorted(PRESETS))}"])
    return {v.name: v.start for v in model_parameter_variables(PRESETS[name]())}
