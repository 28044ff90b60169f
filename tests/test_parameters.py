"""Parameter validation: every bad field is named with its value and the allowed range."""

from __future__ import annotations

import math

import pytest

from cosim import (
    EARTH_LAB,
    MARS,
    BalloonParams,
    Environment,
    ParameterError,
    PayloadParams,
    PlantParams,
    TetherParams,
    UgvParams,
    environment,
    net_buoyancy,
)


@pytest.mark.parametrize(
    "make, field, value",
    [
        (lambda v: BalloonParams(mass=v), "BalloonParams.mass", -1.0),
        (lambda v: BalloonParams(diameter=v), "BalloonParams.diameter", 0.0),
        (lambda v: BalloonParams(drag_coefficient=v), "BalloonParams.drag_coefficient", math.nan),
        (lambda v: PayloadParams(mass=v), "PayloadParams.mass", 0.0),
        (lambda v: PayloadParams(tether_length=v), "PayloadParams.tether_length", 0.0),
        (lambda v: TetherParams(length=v), "TetherParams.length", -4.0),
        (lambda v: TetherParams(stiffness=v), "TetherParams.stiffness", math.inf),
        (lambda v: TetherParams(model=v), "TetherParams.model", "bungee"),
        (lambda v: TetherParams(count=v), "TetherParams.count", 0),
        (lambda v: UgvParams(a_max=v), "UgvParams.a_max", -0.1),
        (lambda v: UgvParams(wheel_radius=v), "UgvParams.wheel_radius", "five"),
    ],
)
def test_invalid_value_names_field_and_value(make, field, value):
    with pytest.raises(ParameterError) as info:
        make(value)
    message = str(info.value)
    assert field in message
    assert repr(value) in message


def test_every_problem_is_reported_at_once():
    with pytest.raises(ParameterError) as info:
        BalloonParams(mass=-1.0, diameter=math.nan)
    assert len(info.value.problems) == 2


def test_balloon_that_cannot_lift_its_structure_is_refused():
    # 2.2 m envelope displaces (1.2 - 0.166) * 5.575 = 5.77 kg of air: 6 kg cannot float.
    with pytest.raises(ParameterError, match="cannot lift its own structure"):
        PlantParams(balloon=BalloonParams(mass=6.0))


def test_gas_heavier_than_air_is_refused():
    with pytest.raises(ParameterError, match="rho_gas"):
        Environment("x", rho_air=1.0, rho_gas=1.5, g=9.81, temperature=290.0, pressure=1e5)


def test_paper_balloon_lifts_about_two_kilograms_in_the_lab():
    # The paper: 3.6 kg, 2.2 m, "capable to lift a payload of up to 2 kg".
    spare_mass = net_buoyancy(BalloonParams(), EARTH_LAB) / EARTH_LAB.g
    assert 1.9 < spare_mass < 2.4


def test_paper_balloon_cannot_float_on_mars():
    with pytest.raises(ParameterError, match="cannot lift"):
        PlantParams(environment=MARS)


def test_presets_by_name():
    assert environment("mars").g == pytest.approx(3.711)
    assert environment("earth_lab").rho_air == pytest.approx(1.2)
    with pytest.raises(ParameterError, match="earth_lab, mars"):
        environment("venus")


def test_helium_density_at_room_temperature_matches_handbook():
    # CRC handbook: helium 0.1664 kg/m^3 at 20 degC, 1 atm.
    assert EARTH_LAB.rho_gas == pytest.approx(0.1664, rel=2e-3)


def test_envelope_sized_for_a_payload_floats_it_exactly():
    from cosim.lift import MYLAR_12UM_AREAL_DENSITY, diameter_for_payload

    d = diameter_for_payload(MARS, 1.0, MYLAR_12UM_AREAL_DENSITY)
    envelope = BalloonParams(mass=MYLAR_12UM_AREAL_DENSITY * math.pi * d**2, diameter=d)
    assert net_buoyancy(envelope, MARS) == pytest.approx(1.0 * MARS.g, rel=1e-9)
