"""Controller behind Mpc.fmu: computes the three UGVs' accelerations.

Inputs   payload.x/y/z [m], payload.vx/vy/vz [m/s], payload.phi/theta [rad],
         payload.dphi/dtheta [rad/s]; ugv{i}.x/y [m], ugv{i}.vx/vy [m/s] (i = 1..3)
         (names match the BalloonPlant and Ugv outputs)
Outputs  ugv{i}.ax/ay [m/s2], ugv{i}.alpha [rad/s2]; ref.x/y/z [m]; solve_time [s]; status
Params   controller.kind ('baseline': the PD law of cosim.controllers.baseline, not an MPC),
         reference.waypoints (rows 't x y z', held between rows), baseline.* gains

Each doStep(t, dt) computes the command from the inputs at t and holds it
over [t, t + dt]; the outputs show it from the end of that call. A master that
steps the controller before the UGVs (Gauss-Seidel) applies it without delay.
Status: 0 ok, 1 fallback to the previous plan, 2 stopping the UGVs.
"""

from __future__ import annotations

import time
from dataclasses import fields
from typing import Any

import numpy as np

from ..controllers.baseline import BaselineGains, baseline_command
from ..errors import ParameterError
from ..reference import PAPER_WAYPOINTS, WaypointTable
from .component import Component, build_parameters
from .variables import Variable, parameter_variables

N_UGV = 3
CONTROLLER_KINDS = ("baseline",)
PAYLOAD_INPUTS = {
    "payload.x": "m", "payload.y": "m", "payload.z": "m",
    "payload.vx": "m/s", "payload.vy": "m/s", "payload.vz": "m/s",
    "payload.phi": "rad", "payload.theta": "rad",
    "payload.dphi": "rad/s", "payload.dtheta": "rad/s",
}
UGV_INPUTS = {"x": "m", "y": "m", "vx": "m/s", "vy": "m/s"}
STATUS_OK, STATUS_FALLBACK, STATUS_STOPPING = 0, 1, 2


def controller_variables() -> list[Variable]:
    """Every variable of Mpc.fmu (the names are a contract)."""
    variables = [
        Variable("controller.kind", "parameter", "control law: " + ", ".join(CONTROLLER_KINDS), None, "baseline", "String"),
        Variable("reference.waypoints", "parameter", "payload reference rows 't x y z' [s, m], held between rows", None, PAPER_WAYPOINTS, "String"),
    ]
    variables += parameter_variables("baseline", BaselineGains())
    for name, unit in PAYLOAD_INPUTS.items():
        variables.append(Variable(name, "input", f"measured {name}", unit, 0.0))
    for i in range(1, N_UGV + 1):
        for field_name, unit in UGV_INPUTS.items():
            variables.append(Variable(f"ugv{i}.{field_name}", "input", f"measured UGV {i} {field_name}", unit, 0.0))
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
        gain_names = [f.name for f in fields(BaselineGains)]
        self.gains, self.waypoints, _ = build_parameters(
            [
                ("BaselineGains", "baseline", lambda: BaselineGains(**{n: self.values[f"baseline.{n}"] for n in gain_names})),
                ("reference", "reference", lambda: WaypointTable.parse(str(self.values["reference.waypoints"]))),
                ("controller", "controller", lambda: _check_kind(kind)),
            ]
        )
        self._reference = self.waypoints.at(self.time)

    def advance(self, t: float, dt: float) -> None:
        started = time.perf_counter()
        payload = np.array(self.inputs(list(PAYLOAD_INPUTS)))
        ugv = np.array(self.inputs([f"ugv{i}.{f}" for i in range(1, N_UGV + 1) for f in UGV_INPUTS])).reshape(N_UGV, 4)
        self._reference = self.waypoints.at(t)
        self._command = baseline_command(self.gains, self._reference, payload[0:3], payload[3:6], ugv[:, 0:2], ugv[:, 2:4])
        self._status = STATUS_OK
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
            "command": self._command.tolist(),
            "reference": list(map(float, self._reference)),
            "solve_time": self._solve_time,
            "status": self._status,
        }

    def restore_internal(self, internal: Any) -> None:
        self._command = np.array(internal["command"])
        self._reference = np.array(internal["reference"])
        self._solve_time = internal["solve_time"]
        self._status = internal["status"]


def _check_kind(kind: object) -> str:
    if kind not in CONTROLLER_KINDS:
        raise ParameterError([f"controller.kind = {kind!r}: allowed: {', '.join(CONTROLLER_KINDS)}"])
    return str(kind)
