"""Lift budget of a spherical balloon: what it carries, and what envelope a payload needs.

    payload capacity   m_max = [(rho_a - rho_g) V - m_B] = F_Bz / g      [kg]
    envelope mass      m_B = sigma pi d^2  (areal density sigma [kg/m^2])
    needed diameter    (rho_a - rho_g) pi d^3 / 6 = sigma pi d^2 + m_payload

Run ``python -m cosim.lift`` for the table quoted in docs/model.md.
"""

from __future__ import annotations

import math

from scipy.optimize import brentq

from .parameters import EARTH_LAB, MARS, MYLAR_12UM_AREAL_DENSITY, BalloonParams, Environment, net_buoyancy

#: Areal density of the paper's PVC envelope: 3.6 kg over pi (2.2 m)^2 [kg/m^2].
PAPER_ENVELOPE_AREAL_DENSITY = 3.6 / (math.pi * 2.2**2)


def payload_capacity(balloon: BalloonParams, env: Environment) -> float:
    """Largest payload mass [kg] the balloon holds up (negative: it cannot lift itself)."""
    return net_buoyancy(balloon, env) / env.g


def diameter_for_payload(env: Environment, payload_mass: float, areal_density: float) -> float:
    """Smallest envelope diameter [m] that floats ``payload_mass`` [kg] with neutral net lift."""

    def excess_lift(d: float) -> float:  # [kg]: payload capacity of a sphere of this film, less the payload
        return payload_capacity(BalloonParams(mass=areal_density * math.pi * d**2, diameter=d), env) - payload_mass

    upper = 1.0
    while excess_lift(upper) <= 0.0:
        upper *= 2.0
    return brentq(excess_lift, 1e-6, upper, xtol=1e-9)


def lift_table() -> list[str]:
    """Lines of the lift budget for the paper's balloon in each environment preset."""
    paper = BalloonParams()
    lines = [f"paper balloon: d = {paper.diameter} m, m_B = {paper.mass} kg, V = {paper.volume:.3f} m^3"]
    for env in (EARTH_LAB, MARS):
        lines.append(
            f"{env.name:9s}: rho_air {env.rho_air:.4g} kg/m^3, rho_He {env.rho_gas:.4g} kg/m^3, "
            f"net buoyancy {net_buoyancy(paper, env):8.3f} N, payload capacity {payload_capacity(paper, env):7.3f} kg"
        )
    for name, sigma in (("paper PVC", PAPER_ENVELOPE_AREAL_DENSITY), ("12 um Mylar", MYLAR_12UM_AREAL_DENSITY)):
        d = diameter_for_payload(MARS, 1.0, sigma)
        lines.append(
            f"mars, 1 kg payload, {name} envelope ({sigma:.4f} kg/m^2): diameter >= {d:.2f} m, "
            f"envelope mass {sigma * math.pi * d**2:.2f} kg"
        )
    return lines


def main() -> int:
    """The command line entry point; returns the exit code."""
    print("\n".join(lift_table()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
