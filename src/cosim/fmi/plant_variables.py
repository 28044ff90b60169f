"""BalloonPlant.fmu's variables: balloon + payload + n robot tethers (n = 3, or the build's --robots).

Inputs   ugv{i}.x, .y [m], .vx, .vy [m/s], .ax, .ay [m/s2] (i = 1..n), wind.vx/vy/vz [m/s]
Outputs  every plant signal (cosim.plant.PlantModel.output_names): balloon and payload
         pose and rates, payload swing angles and rates, tensions, stretches
Params   env.*, balloon.*, payload.*, tether.* (cosim.parameters), integrator.max_substep [s],
         integrator.expected_step [s]

The native FMU (fmus/native/c/plant.c) behind them: within a step the UGVs are
extrapolated at the acceleration they report at its start. The plant starts at
the static equilibrium for the UGV positions it has when initialised; if the
first step sees other positions (a master that sets inputs only after
initialisation), it restarts from the equilibrium of those.
"""

from __future__ import annotations

from ..integrators import DEFAULT_MAX_SUBSTEP
from ..parameters import (ENV_FIELDS, EARTH_LAB, N_UGV, POSITIVE, BalloonParams, PayloadParams, PhysicalLimits,
                          TetherParams)
from ..plant import STATE_NAMES, WIND_NAMES, signal_info, ugv_input_names
from ..simulate import ring_positions
from .variables import Variable, parameter_variables

EXPECTED_STEP = 0.05  # [s]: the paper robots' command period (20 Hz)

#: Default UGV ring radius [m] of the input start values: the payload hangs ~0.43 m above ground.
DEFAULT_RING_RADIUS = 3.5


def _output_names(robots: int) -> list[str]:
    names = list(STATE_NAMES) + ["payload.phi", "payload.theta", "payload.dphi", "payload.dtheta"]
    names += ["payload.tension", "ground.normal_force"]
    for i in range(1, robots + 1):
        names += [f"tether{i}.tension", f"tether{i}.stretch"]
    return names


def plant_variables(robots: int = N_UGV) -> list[Variable]:
    """Every variable of BalloonPlant.fmu for ``robots`` robots (the names are a contract)."""
    variables = parameter_variables("env", EARTH_LAB, ENV_FIELDS)
    variables += parameter_variables("balloon", BalloonParams())
    variables += parameter_variables("payload", PayloadParams())
    variables += [v for v in parameter_variables("tether", TetherParams()) if v.name != "tether.count"]
    variables += parameter_variables("limits", PhysicalLimits())
    variables += [
        Variable("integrator.max_substep", "parameter", "longest internal RK4 sub-step", "s", DEFAULT_MAX_SUBSTEP,
                 bounds=POSITIVE),
        Variable("integrator.expected_step", "parameter", "communication step the integrator is built for at "
                 "initialisation (others work; their first step builds it, ~60 ms)", "s", EXPECTED_STEP,
                 bounds=POSITIVE),
    ]
    ring = ring_positions(DEFAULT_RING_RADIUS, robots)
    ugv_inputs = ugv_input_names(robots)
    for name in ugv_inputs:
        i, field_name = int(name.split(".")[0][3:]) - 1, name.split(".")[1]
        start = {"x": ring[i, 0], "y": ring[i, 1]}.get(field_name, 0.0)
        variables.append(Variable(name, "input", signal_info(name)[1], signal_info(name)[0], float(start)))
    for name in WIND_NAMES:
        variables.append(Variable(name, "input", signal_info(name)[1], signal_info(name)[0], 0.0))
    for name in _output_names(robots):
        unit, text = signal_info(name)
        depends = tuple(ugv_inputs) if name.startswith("tether") else ()
        variables.append(Variable(name, "output", text, unit, depends_on=depends))
    return variables
