"""Mpc.fmu's variables (the names are a contract) and the prediction model its default parameters describe.

Mpc.fmu computes the n UGVs' accelerations (n = 3, or the build's --robots); its C is fmus/native/c/mpc.c over
src/cosim/csrc (cosim_mpc_sample, the baseline law), which implements what follows.

Inputs   balloon.x/y/z [m], balloon.phi/theta/psi [rad] and their rates, payload.x/y/z [m],
         payload.vx/vy/vz [m/s], payload.phi/theta [rad], payload.dphi/dtheta [rad/s];
         ugv{i}.x/y [m], ugv{i}.theta [rad], ugv{i}.vx/vy [m/s], ugv{i}.omega [rad/s]
         (names match the BalloonPlant and Ugv outputs); ground.normal_force [N] (the payload's string is
         slack while the ground carries more than half its weight); wind.vx/vy/vz [m/s], the measured
         wind the prediction assumes over the horizon (default 0: calm air; Wind.fmu's outputs)
Outputs  ugv{i}.ax/ay [m/s2], ugv{i}.alpha [rad/s2]; ref.x/y/z [m]; solve_time [s]; status;
         estimate.balloon.fx/fy/fz [N], .tx/ty/tz [N.m], estimate.payload.fx/fy/fz [N]: the offset-free MPC's disturbance
         estimate (cosim.mpc.disturbance; 0 for kinds without one)
Params   controller.kind: a kind of cosim.controllers.registry ('ltv' or 'nmpc': cosim.mpc; 'baseline':
         a PD law, not an MPC); reference.waypoints (rows 't x y z', held
         between rows); timing.compute_time, timing.compute_budget: when a command takes
         effect (cosim.controllers.timing: at once, after the measured solve time, or a budget);
         the prediction model's env.*, balloon.*, payload.*, tether.* (they must describe the
         plant); mpc.* settings; baseline.* gains

The controller samples every mpc.sample_time T_s (the first doStep, then the doStep
starting T_s later) and holds its outputs in between; its communication step h
must divide T_s. The command computed in doStep(t, h) reaches the robots at
t + h, when a Jacobi master publishes the step's outputs: that latency tau = h is
what the MPC models (the previous command applies during [t, t + h]). With h = T_s
(the paper's grid) the command waits a whole sample; with the base step of the
paper's robots (0.05 s) it waits 50 ms, as on robots whose controller computes in
milliseconds. With timing.compute_time 'measured' or 'budget' it waits for its computation too, n
steps (cosim.controllers.timing), and the law models that delay (the last sample's, at most T_s).
Status (cosim.controller_status): 0 ok, 1 fallback to the previous plan, 2 stopping the UGVs, 3 ok
with a robot that stopped following its commands planned standing still, 4 the tension bounds soft (no
plan kept them), 5 late (the solve overran its sample); each change is warned of once.
"""

from __future__ import annotations

from dataclasses import fields, replace

from ..controllers.baseline import BaselineGains
from ..controllers.registry import CONTROLLERS
from ..controller_status import status_legend
from ..controllers.timing import ComputeTiming
from ..mpc.controller import MpcSettings, mpc_setting_names
from ..mpc.prediction import DISTURBANCE_FIELDS
from ..parameters import (ENV_FIELDS, EARTH_LAB, N_UGV, BalloonParams, PayloadParams, PlantParams, TetherParams,
                          UgvParams, build_parameters)
from ..plant import WIND_NAMES
from ..robot_layout import COMMAND, COMMAND_MEANING, MOTION, UNITS, robot_name
from ..presets import SHARED_GROUPS
from ..reference import PAPER_WAYPOINTS
from .variables import Variable, parameter_variables

BALLOON_INPUTS = {
    "balloon.x": "m", "balloon.y": "m", "balloon.z": "m",
    "balloon.phi": "rad", "balloon.theta": "rad", "balloon.psi": "rad",
    "balloon.vx": "m/s", "balloon.vy": "m/s", "balloon.vz": "m/s",
    "balloon.dphi": "rad/s", "balloon.dtheta": "rad/s", "balloon.dpsi": "rad/s",
}
PAYLOAD_INPUTS = {
    "payload.x": "m", "payload.y": "m", "payload.z": "m",
    "payload.vx": "m/s", "payload.vy": "m/s", "payload.vz": "m/s",
    "payload.phi": "rad", "payload.theta": "rad",
    "payload.dphi": "rad/s", "payload.dtheta": "rad/s",
}
#: The ground's measured normal force on the payload (BalloonPlant.fmu's output of that name).
GROUND_FORCE = "ground.normal_force"
UGV_INPUTS = {name: UNITS[name] for name in MOTION}
#: The shared payload and tether fields (cosim.presets.SHARED_GROUPS).
MODEL_FIELDS = {prefix: names for prefix, _attribute, names in SHARED_GROUPS if prefix in ("payload", "tether")}


def model_parameter_variables(params: PlantParams) -> list[Variable]:
    """The prediction model's parameters (env.*, balloon.*, payload.*, tether.*), start values from ``params``.

    They carry the plant's names (cosim.presets.SHARED_GROUPS): a scenario binds one shared value to both.
    """
    return [v for prefix, attribute, names in SHARED_GROUPS
            for v in parameter_variables(prefix, getattr(params, attribute), names)]


def controller_variables(robots: int = N_UGV) -> list[Variable]:
    """Every variable of Mpc.fmu for ``robots`` robots (the names are a contract)."""
    variables = [
        Variable("controller.kind", "parameter", "control law: " + ", ".join(CONTROLLERS), None, "ltv", "String"),
        Variable("reference.waypoints", "parameter", "payload reference rows 't x y z' [s, m], held between rows", None,
                 PAPER_WAYPOINTS, "String"),
    ]
    variables += parameter_variables("timing", ComputeTiming())
    variables += parameter_variables("baseline", BaselineGains())
    variables += parameter_variables("mpc", MpcSettings(), tuple(mpc_setting_names()))
    variables += model_parameter_variables(PlantParams())
    variables += parameter_variables("", UgvParams(), ("a_max",))
    for name, unit in BALLOON_INPUTS.items():
        variables.append(Variable(name, "input", f"measured {name}", unit, 0.0))
    for name, unit in PAYLOAD_INPUTS.items():
        variables.append(Variable(name, "input", f"measured {name}", unit, 0.0))
    for i in range(1, robots + 1):
        for field_name, unit in UGV_INPUTS.items():
            variables.append(Variable(f"{robot_name(i)}.{field_name}", "input", f"measured UGV {i} {field_name}", unit, 0.0))
    variables.append(Variable(GROUND_FORCE, "input", "measured normal force of the ground on the payload (0: not "
                              "measured, the payload hangs; more than half its weight: its string is slack)", "N", 0.0))
    for name, axis in zip(WIND_NAMES, "xyz"):
        variables.append(Variable(name, "input", f"measured wind, inertial {axis} (held over the horizon)", "m/s", 0.0))
    variables += [Variable(f"{robot_name(i)}.{name}", "output", f"UGV {i} commanded {COMMAND_MEANING[name]}", UNITS[name])
                  for i in range(1, robots + 1) for name in COMMAND]
    variables += [
        Variable("ref.x", "output", "payload reference now, inertial x", "m"),
        Variable("ref.y", "output", "payload reference now, inertial y", "m"),
        Variable("ref.z", "output", "payload reference now, height", "m"),
        Variable("solve_time", "output", "wall time of the last controller computation", "s"),
        Variable("status", "output", status_legend(), None, type="Integer"),
    ]
    for name in DISTURBANCE_FIELDS:
        body, axis = name.split(".")
        what = (f"torque on the {body}, body {axis[-1]}", "N.m") if axis.startswith("t") else \
            (f"force on the {body}, inertial {axis[-1]}", "N")
        variables.append(Variable(f"estimate.{name}", "output", f"estimated disturbance {what[0]}", what[1]))
    return variables


def model_params(values: dict, robots: int = N_UGV) -> PlantParams:
    """The prediction model's PlantParams from Mpc.fmu's env.*, balloon.*, payload.*, tether.* values by name
    (ParameterError naming each bad one)."""
    v = values
    env, balloon, payload, tethers = build_parameters(
        [
            ("Environment", "env", lambda: replace(EARTH_LAB, name="mpc-model", **{n: v[f"env.{n}"] for n in ENV_FIELDS})),
            ("BalloonParams", "balloon",
             lambda: BalloonParams(**{f.name: v[f"balloon.{f.name}"] for f in fields(BalloonParams)})),
            ("PayloadParams", "payload", lambda: PayloadParams(**{n: v[f"payload.{n}"] for n in MODEL_FIELDS["payload"]})),
            ("TetherParams", "tether",
             lambda: TetherParams(model="rigid", count=robots, **{n: v[f"tether.{n}"] for n in MODEL_FIELDS["tether"]})),
        ]
    )
    (params,) = build_parameters([("BalloonParams", "balloon", lambda: PlantParams(env, balloon, payload, tethers))])
    return params


def default_values(robots: int = N_UGV) -> dict:
    """Mpc.fmu's parameters at their start values, by name."""
    return {v.name: v.start for v in controller_variables(robots) if v.causality == "parameter"}
