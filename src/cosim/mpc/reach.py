"""Which payload references the tethers and the workspace allow: checked when Mpc.fmu initialises (its C,
fmus/native/c/mpc.c, over ``geometry_function`` generated as C), by the rules below.

With the payload hanging straight below the balloon at height z_P, the tether anchors stand at
h = z_P + l_P + R + R sin e above the ground (l_P the payload string, R the balloon's radius, e the
anchors' elevation on the envelope, cosim.bodies), and a tether of length L reaches the ground
rho = sqrt(L^2 - h^2) + R cos e from the balloon's axis: the robots' ring about the payload. So

- z_P <= L - l_P - R - R sin e: above it no tether reaches the ground (the tethers would stand
  vertical at it, and pull the balloon sideways as soon as it moves);
- a tether steeper than STEEP_TETHER holds the balloon sideways only weakly (warned of);
- the robots must stay in the workspace |x|, |y| <= mpc.max_ugv_position: an n-gon of radius rho
  about (x_P, y_P) reaches at least rho cos(pi / n) further along any axis (refused beyond it) and
  rho along some (warned of);
- the payload box of the MPC (mpc.max_payload_horizontal, payload_min_z, payload_max_z).
"""

from __future__ import annotations

import math

import casadi as ca

from ..bodies import payload_anchor_body, tether_anchor_body
from ..parameters import PlantParams
from .parametric import parameter_vector, symbolic_params

#: A tether steeper than this elevation above the horizontal [rad] holds the balloon sideways only weakly.
STEEP_TETHER = math.radians(75.0)


def geometry_function(params: PlantParams) -> ca.Function:
    """mpc_geometry (p) -> (h - z_P, R cos e) [m]: how far the tether anchors stand above a payload hanging
    straight below the balloon, and how far they are from the balloon's axis; p the model's physical parameters
    (cosim.mpc.parametric: the native Mpc.fmu's reach check calls its generated C)."""
    symbols, p = symbolic_params(params)
    anchor = tether_anchor_body(symbols, 0)  # R [cos e cos a, cos e sin a, sin e]
    height = symbols.payload.tether_length - payload_anchor_body(symbols)[2] + anchor[2]
    return ca.Function("mpc_geometry", [p], [height, ca.sqrt(anchor[0] ** 2 + anchor[1] ** 2)])


def _geometry(params: PlantParams) -> tuple[float, float]:
    height, radius = geometry_function(params)(parameter_vector(params))
    return float(height), float(radius)


def anchor_height_over_payload(params: PlantParams) -> float:
    """h - z_P [m]: how far the tether anchors stand above a payload hanging straight below the balloon."""
    return _geometry(params)[0]


def highest_payload(params: PlantParams) -> float:
    """The highest payload height [m] the tethers allow: L - l_P - R - R sin e."""
    return params.tethers.length - anchor_height_over_payload(params)


def ring_radius(params: PlantParams, payload_height: float) -> float:
    """rho [m]: the robots' distance from the balloon's axis with the payload hanging at ``payload_height``."""
    above, anchor_r = _geometry(params)
    height = payload_height + above
    return math.sqrt(max(params.tethers.length**2 - height**2, 0.0)) + anchor_r
