"""Helpers shared by the tests."""

from __future__ import annotations

from dataclasses import replace

from cosim.parameters import PlantParams

#: UGV ring radius [m] at which the default payload hangs ~0.43 m above the ground.
HANGING_RADIUS = 3.5


def conservative(params: PlantParams) -> PlantParams:
    """The same plant with every dissipative element switched off."""
    return replace(
        params,
        balloon=replace(params.balloon, drag_coefficient=0.0, rotational_damping=0.0),
        payload=replace(params.payload, drag_coefficient=0.0, tether_damping=0.0),
        tethers=replace(params.tethers, damping=0.0),
    )
