"""The modelDescription.xml of every FMU: valid for fmpy, complete, and the variable contract."""

from __future__ import annotations

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

CONTRACT = {
    "BalloonPlant": {
        "input": [f"ugv{i}.{f}" for i in (1, 2, 3) for f in ("x", "y", "vx", "vy", "ax", "ay")]
        + ["wind.vx", "wind.vy", "wind.vz"],
        "output": [
            *(f"payload.{f}" for f in ("x", "y", "z", "vx", "vy", "vz", "phi", "theta", "dphi", "dtheta")),
            *(f"balloon.{f}" for f in ("x", "y", "z", "phi", "theta", "psi", "vx", "vy", "vz", "dphi", "dtheta", "dpsi")),
            "tether1.tension", "tether2.tension", "tether3.tension", "payload.tension",
        ],
        "parameter": [
            "balloon.mass", "balloon.diameter", "payload.mass", "payload.tether_length", "tether.length",
            "tether.model", "tether.stiffness", "tether.damping", "balloon.drag_coefficient",
            "env.rho_air", "env.rho_gas", "env.g",
        ],
    },
    "Ugv": {
        "input": ["ax", "ay", "alpha"],
        "output": ["x", "y", "theta", "vx", "vy", "omega", "wheel_fl", "wheel_fr", "wheel_rl", "wheel_rr"],
        "parameter": ["x0", "y0", "theta0", "a_max", "wheel_radius", "lx", "ly"],
    },
    "Mpc": {
        "input": ["payload.x", "payload.y", "payload.z", "payload.dphi", "payload.dtheta", "ugv1.x", "ugv3.vy",
                  "wind.vx", "wind.vy", "wind.vz"],
        "output": [f"ugv{i}.{f}" for i in (1, 2, 3) for f in ("ax", "ay", "alpha")]
        + ["ref.x", "ref.y", "ref.z", "solve_time", "status"],
        "parameter": ["reference.waypoints", "controller.kind"],
    },
    "Wind": {
        "output": ["wind.vx", "wind.vy", "wind.vz"],
        "parameter": ["mean_x", "mean_y", "mean_z", "intensity", "vertical_ratio", "time_constant", "seed"],
    },
    "Profile": {
        "output": [f"ugv{i}.{f}" for i in (1, 2, 3) for f in ("ax", "ay", "alpha")],
        "parameter": ["mode", "amplitude", "start", "t_accel", "t_coast", "table", "table.quantity",
                      "ugv1.direction_x", "ugv3.direction_y"],
    },
}


@pytest.mark.parametrize("name", sorted(CONTRACT))
def test_validate_fmu_reports_no_problem(built_fmus, name):
    assert validate_fmu(str(built_fmus[name])) == []


@pytest.mark.parametrize("name", sorted(CONTRACT))
def test_contract_variables_exist_with_their_causality(built_fmus, name):
    md = read_model_description(str(built_fmus[name]))
    causality = {v.name: v.causality for v in md.modelVariables}
    for kind, names in CONTRACT[name].items():
        for variable in names:
            assert causality.get(variable) == kind, f"{name}: {variable} should be a {kind}"


@pytest.mark.parametrize("name", sorted(CONTRACT))
def test_every_real_has_unit_and_description_and_inputs_have_starts(built_fmus, name):
    md = read_model_description(str(built_fmus[name]))
    defined_units = {u.name for u in md.unitDefinitions}
    for v in md.modelVariables:
        assert v.description, v.name
        if v.type == "Real":
            assert v.unit in defined_units, f"{v.name} has unit {v.unit!r}"
        if v.causality in ("input", "parameter"):
            assert v.start is not None, v.name
    assert md.variableNamingConvention == "structured"


@pytest.mark.parametrize("name", sorted(CONTRACT))
def test_state_can_be_saved_and_serialized(built_fmus, name):
    cs = read_model_description(str(built_fmus[name])).coSimulation
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate


def test_tensions_are_declared_to_depend_on_the_ugv_inputs(built_fmus):
    md = read_model_description(str(built_fmus["BalloonPlant"]))
    outputs = {u.variable.name: u for u in md.outputs}
    depends = {d.name for d in outputs["tether1.tension"].dependencies}
    assert "ugv1.x" in depends and "wind.vx" not in depends
    assert outputs["payload.z"].dependencies == []


def test_units_carry_si_base_units(built_fmus):
    md = read_model_description(str(built_fmus["BalloonPlant"]))
    newton = next(u for u in md.unitDefinitions if u.name == "N")
    assert (newton.baseUnit.kg, newton.baseUnit.m, newton.baseUnit.s) == (1, 1, -2)
