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
from .parameters import ENV_FIELDS, PlantParams, mars_plant, quantity_fields

#: The groups of parameters the plant and the controller's prediction model share: (FMU name prefix, PlantParams
#: field, the group's fields shared; None: all). Mpc.fmu declares them under the plant's names
#: (cosim.fmi.controller_variables), so a scenario binds one shared value to both.
SHARED_GROUPS: tuple[tuple[str, str, tuple[str, ...] | None], ...] = (
    ("env", "environment", ENV_FIELDS),
    ("balloon", "balloon", None),
    ("payload", "payload", ("mass", "tether_length", "diameter", "drag_coefficient")),
    ("tether", "tethers", ("length", "stiffness", "attach_elevation", "azimuth_offset")),  # stiffness: > 3 tethers
)

#: Preset name -> the plant it describes.
PRESETS: dict[str, Callable[[], PlantParams]] = {
    "earth": PlantParams,  # the paper's laboratory: cosim.parameters defaults
    "mars": mars_plant,  # Mars atmosphere, 10 m Mylar balloon, 12 m tethers, 2 m payload tether
}


def preset_values(name: str) -> dict[str, object]:
    """FMU parameter name -> value of preset ``name``, for the parameters the plant and the MPC model share."""
    if name not in PRESETS:
        raise ParameterError([f"preset {name!r}: unknown, allowed: {', '.join(sorted(PRESETS))}"])
    return shared_values(PRESETS[name]())


def shared_values(params: PlantParams) -> dict[str, object]:
    """FMU parameter name -> value in ``params`` of every parameter of SHARED_GROUPS."""
    groups = ((prefix, getattr(params, attribute), names) for prefix, attribute, names in SHARED_GROUPS)
    return {f"{prefix}.{f.name}": getattr(group, f.name) for prefix, group, names in groups
            for f in quantity_fields(group, names)}
