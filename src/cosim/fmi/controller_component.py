"""Controller behind Mpc.fmu: computes the three UGVs' accelerations.

Inputs   balloon.x/y/z [m], balloon.phi/theta/psi [rad] and their rates, payload.x/y/z [m],
         payload.vx/vy/vz [m/s], payload.phi/theta [rad], payload.dphi/dtheta [rad/s];
         ugv{i}.x/y [m], ugv{i}.theta [rad], ugv{i}.vx/vy [m/s], ugv{i}.omega [rad/s]
         (names match the BalloonPlant and Ugv outputs); wind.vx/vy/vz [m/s], the measured
         wind the prediction assumes over the horizon (default 0: calm air; Wind.fmu's outputs)
Outputs  ugv{i}.ax/ay [m/s2], ugv{i}.alpha [rad/s2]; ref.x/y/z [m]; solve_time [s]; status
Params   controller.kind: 'ltv' or 'nmpc' (cosim.mpc.controller) or 'baseline' (a PD law,
         cosim.controllers.baseline, not an MPC); reference.waypoints (rows 't x y z', held
         between rows); the prediction model's env.*, balloon.*, payload.*, tether.* (they
         must describe the plant); mpc.* settings; baseline.* gains

The controller samples once per doStep (its communication step is its sample
time). The MPC's command computed in doStep(t, T) is meant for [t + T, t + 2T],
where a Jacobi master applies it (it publishes a component's outputs when its
step ends); during [t, t + T] the previous command applies, and the MPC knows
it. Status: 0 ok, 1 fallback to the previous plan, 2 stopping the UGVs.
"""

from __future__ import annotations

import time
from dataclasses import fields
from typing import Any

import numpy as np

from dataclasses import replace

from ..controllers.baseline import BaselineGains, baseline_command
from ..errors import ParameterError
from ..mpc.controller import MpcController, MpcSettings
from ..plant import WIND_NAMES
from ..parameters import ENV_FIELDS, EARTH_LAB, N_UGV, BalloonParams, PayloadParams, PlantParams, TetherParams, UgvParams
from ..reference import PAPER_WAYPOINTS, WaypointTable
from .component import Component, build_parameters
from .variables import Variable, parameter_variables

CONTROLLER_KINDS = ("ltv", "nmpc", "baseline")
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
UGV_INPUTS = {"x": "m", "y": "m", "theta": "rad", "vx": "m/s", "vy": "m/s", "omega": "rad/s"}
MODEL_FIELDS = {
    "payload": ("mass", "tether_length", "diameter", "drag_coefficient"),
    "tether": ("length", "attach_elevation", "azimuth_offset"),
}
STATUS_OK, STATUS_FALLBACK, STATUS_STOPPING = 0, 1, 2


def model_parameter_variables(params: PlantParams) -> list[Variable]:
    """The prediction model's parameters (env.*, balloon.*, payload.*, tether.*), start values from ``params``.

    They carry the plant's names: a scenario binds one shared value to both (cosim.presets).
    """
    variables = parameter_variables("env", params.environment, ENV_FIELDS)
    variables += parameter_variables("balloon", params.balloon)
    variables += parameter_variables("payload", params.payload, MODEL_FIELDS["payload"])
    variables += parameter_variables("tether", params.tethers, MODEL_FIELDS["tether"])
    return variables


def controller_variables() -> list[Variable]:
    """Every variable of Mpc.fmu (the names are a contract)."""
    variables = [
        Variable("controller.kind", "parameter", "control law: " + ", ".join(CONTROLLER_KINDS), None, "ltv", "String"),
        Variable("reference.waypoints", "parameter", "payload reference rows 't x y z' [s, m], held between rows", None, PAPER_WAYPOINTS, "String"),
    ]
    variables += parameter_variables("baseline", BaselineGains())
    variables += parameter_variables("mpc", MpcSettings(), tuple(f.name for f in fields(MpcSettings) if f.name != "solver"))
    variables += model_parameter_variables(PlantParams())
    variables += parameter_variables("", UgvParams(), ("a_max",))
    for name, unit in BALLOON_INPUTS.items():
        variables.append(Variable(name, "input", f"measured {name}", unit, 0.0))
    for name, unit in PAYLOAD_INPUTS.items():
        variables.append(Variable(name, "input", f"measured {name}", unit, 0.0))
    for i in range(1, N_UGV + 1):
        for field_name, unit in UGV_INPUTS.items():
            variables.append(Variable(f"ugv{i}.{field_name}", "input", f"measured UGV {i} {field_name}", unit, 0.0))
    for name, axis in zip(WIND_NAMES, "xyz"):
        variables.append(Variable(name, "input", f"measured wind, inertial {axis} (held over the horizon)", "m/s", 0.0))
    for i in range(1, N_UGV + 1):
        variables += [
            Variable(f"ugv{i}.ax", "output", f"UGV {i} commanded acceleration, inertial x", "m/s2"),
            Variable(f"ugv{i}.ay", "output", f"UGV {i} commanded acceleration, inertial y", "m/s2"),
            Variable(f"ugv{i}.alpha", "output", f"UGV {i} commanded yaw acceleration", "rad/s2"),
        ]
    variables += [
        Variable("ref.x", "output", "payload reference now, inertial x", "m"),
        Variable("ref.y", "output", "payload reference now, inertial y", "m"),
        Variable("ref.z", "output", "payload reference now, height", "m"),
        Variable("solve_time", "output", "wall time of the last controller computation", "s"),
        Variable("status", "output", "0 ok, 1 fallback to previous plan, 2 stopping", None, type="Integer"),
    ]
    return variables


class ControllerComponent(Component):
    """Mpc.fmu's core: reads measurements, writes held UGV accelerations."""

    def __init__(self) -> None:
        super().__init__(controller_variables())
        self._command = np.zeros((N_UGV, 3))
        self._reference = np.zeros(3)
        self._solve_time = 0.0
        self._status = STATUS_OK

    def setup(self) -> None:
        kind = self.values["controller.kind"]
        v = self.values
        gain_names = [f.name for f in fields(BaselineGains)]
        setting_names = [f.name for f in fields(MpcSettings) if f.name != "solver"]
        self.gains, self.waypoints, self.kind, plant, settings = build_parameters(
            [
                ("BaselineGains", "baseline", lambda: BaselineGains(**{n: v[f"baseline.{n}"] for n in gain_names})),
                ("reference", "reference", lambda: WaypointTable.parse(str(v["reference.waypoints"]))),
                ("controller", "controller", lambda: _check_kind(kind)),
                ("model", "model", self._model_params),
                ("MpcSettings", "mpc", lambda: MpcSettings(**{n: v[f"mpc.{n}"] for n in setting_names},
                                                            solver=kind if kind in ("ltv", "nmpc") else "ltv")),
            ]
        )
        self.mpc = None
        if self.kind in ("ltv", "nmpc"):
            self.mpc = MpcController(plant, UgvParams(a_max=v["a_max"]), settings)
        self._reference = self.waypoints.at(self.time)

    def _model_params(self) -> PlantParams:
        v = self.values
        env, balloon, payload, tethers = build_parameters(
            [
                ("Environment", "env", lambda: replace(EARTH_LAB, name="mpc-model", **{n: v[f"env.{n}"] for n in ENV_FIELDS})),
                ("BalloonParams", "balloon", lambda: BalloonParams(**{f.name: v[f"balloon.{f.name}"] for f in fields(BalloonParams)})),
                ("PayloadParams", "payload", lambda: PayloadParams(**{n: v[f"payload.{n}"] for n in MODEL_FIELDS["payload"]})),
                ("TetherParams", "tether", lambda: TetherParams(model="rigid", **{n: v[f"tether.{n}"] for n in MODEL_FIELDS["tether"]})),
            ]
        )
        (params,) = build_parameters([("BalloonParams", "balloon", lambda: PlantParams(env, balloon, payload, tethers))])
        return params

    def advance(self, t: float, dt: float) -> None:
        started = time.perf_counter()
        payload = np.array(self.inputs(list(PAYLOAD_INPUTS)))
        names = [f"ugv{i}.{f}" for i in range(1, N_UGV + 1) for f in UGV_INPUTS]
        ugv = np.array(self.inputs(names)).reshape(N_UGV, len(UGV_INPUTS))
        self._reference = self.waypoints.at(t)
        if self.mpc is None:
            self._command = baseline_command(self.gains, self._reference, payload[0:3], payload[3:6], ugv[:, 0:2], ugv[:, 3:5])
            self._status = STATUS_OK
        else:
            balloon = np.array(self.inputs(list(BALLOON_INPUTS)))
            state = np.concatenate([balloon[0:6], payload[6:8], balloon[6:12], payload[8:10], ugv.ravel()])
            horizon = self.mpc.settings.horizon
            preview = self.waypoints.at(t + dt * np.arange(1, horizon + 1))
            result = self.mpc.solve(state, preview, np.array(self.inputs(list(WIND_NAMES))))
            self._command, self._status = result.accelerations, result.status
            if result.status != STATUS_OK:
                self.warnings.append(f"t = {t:.6g} s: MPC status {result.status}: {result.message}")
        self._solve_time = time.perf_counter() - started

    def compute_outputs(self) -> dict[str, Any]:
        outputs: dict[str, Any] = {}
        for i in range(N_UGV):
            for k, name in enumerate(("ax", "ay", "alpha")):
                outputs[f"ugv{i + 1}.{name}"] = float(self._command[i, k])
        outputs.update({"ref.x": self._reference[0], "ref.y": self._reference[1], "ref.z": self._reference[2]})
        outputs.update({"solve_time": self._solve_time, "status": self._status})
        return {k: (v if isinstance(v, int) else float(v)) for k, v in outputs.items()}

    def internal_state(self) -> Any:
        return {
            "mpc": None if self.mpc is None else self.mpc.memory(),
            "command": self._command.tolist(),
            "reference": list(map(float, self._reference)),
            "solve_time": self._solve_time,
            "status": self._status,
        }

    def restore_internal(self, internal: Any) -> None:
        if self.mpc is not None and internal["mpc"] is not None:
            self.mpc.restore(internal["mpc"])
        self._command = np.array(internal["command"])
        self._reference = np.array(internal["reference"])
        self._solve_time = internal["solve_time"]
        self._status = internal["status"]


def _check_kind(kind: object) -> str:
    if kind not in CONTROLLER_KINDS:
        raise ParameterError([f"controller.kind = {kind!r}: allowed: {', '.join(CONTROLLER_KINDS)}"])
    return str(kind)
