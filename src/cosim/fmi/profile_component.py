"""Profile: feed-forward UGV accelerations, from rest-to-rest moves or a table, as an FMU core.

Outputs  ugv{i}.ax, ugv{i}.ay [m/s2], ugv{i}.alpha [rad/s2] (always 0), i = 1..n (n = 3, or the build's
         --robots): the same names
         as Mpc.fmu's outputs, for the Ugv inputs ax, ay, alpha
Params   mode: 'moves' or 'table'.
         moves (cosim.profiles.RestToRestMove, the paper's validation experiments): amplitude
         [m/s2], start, t_accel, t_coast [s] shared by all UGVs, ugv{i}.direction_x/_y (a unit
         vector, or 0, 0 for a UGV that stays);
         table (cosim.profiles.ProfileTable): table (rows 't a1x a1y ... anx any'),
         table.quantity: 'acceleration' (held between rows) or 'velocity' (linear; its slope)

The output published at the end of a step is the acceleration at that time, which a Jacobi
master hands to the UGVs for the next step: a piecewise-constant profile with its switching
times on the step grid is applied exactly.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from ..robot_layout import COMMAND, COMMAND_MEANING, UNITS, robot_name
from ..errors import ParameterError
from ..parameters import N_UGV, NON_NEGATIVE, POSITIVE, check_robot_count
from ..profiles import ProfileTable, RestToRestMove, move_parameters, profile_fmu_functions
from ..parameters import build_parameters
from .component import Component
from .variables import Variable

MODES = ("moves", "table")
#: Every UGV's default direction of motion (the paper's Case 1: all along +x).
CASE1_DIRECTION = (1.0, 0.0)


def profile_variables(robots: int = N_UGV) -> list[Variable]:
    """Every variable of Profile.fmu for ``robots`` robots (the names are a contract)."""
    variables = [
        Variable("mode", "parameter", "'moves' (rest-to-rest moves) or 'table'", None, "moves", "String"),
        Variable("amplitude", "parameter", "acceleration magnitude of every move", "m/s2", 0.05, bounds=POSITIVE),
        Variable("start", "parameter", "time the moves begin", "s", 1.0, bounds=NON_NEGATIVE),
        Variable("t_accel", "parameter", "duration of the acceleration and of the deceleration phase", "s", 2.0,
                 bounds=POSITIVE),
        Variable("t_coast", "parameter", "duration of the constant-velocity phase between them", "s", 0.0,
                 bounds=NON_NEGATIVE),
        Variable("table", "parameter", "rows 't a1x a1y ... anx any', n robots (mode table)", None,
                 " ".join(["0"] * (1 + 2 * robots)), "String"),
        Variable("table.quantity", "parameter", "'acceleration' (held) or 'velocity' (linear)", None, "acceleration", "String"),
    ]
    dx, dy = CASE1_DIRECTION
    for i in range(1, robots + 1):
        variables += [Variable(f"{robot_name(i)}.direction_{axis}", "parameter", f"UGV {i} direction of motion, {axis}",
                               "1", start) for axis, start in (("x", dx), ("y", dy))]
    variables += [Variable(f"{robot_name(i)}.{name}", "output", f"UGV {i} feed-forward {COMMAND_MEANING[name]}",
                           UNITS[name]) for i in range(1, robots + 1) for name in COMMAND]
    return variables


class ProfileComponent(Component):
    """The profile generator behind Profile.fmu."""

    def __init__(self, robots: int = N_UGV) -> None:
        self.robots = check_robot_count(robots)
        super().__init__(profile_variables(robots))
        self._accelerations = lambda t: np.zeros((robots, 2))

    def setup(self) -> None:
        """Validate the parameters and build the model (ParameterError listing every problem)."""
        v = self.values
        mode = v["mode"]
        if mode not in MODES:
            raise ParameterError([f"mode = {mode!r}: allowed: {', '.join(MODES)}"])
        if mode == "table":
            (table,) = build_parameters([("table", "table",
                                          lambda: ProfileTable.parse(v["table"], self.robots, v["table.quantity"]))])
            self._accelerations = table.acceleration
            return
        self._moves()  # every problem of the moves named at once
        moves = profile_fmu_functions(self.robots)["profile_moves"]
        p = np.array([float(v[name]) for name in move_parameters(self.robots)])
        self._accelerations = lambda t: np.asarray(moves(t, p)).reshape(self.robots, 3)[:, 0:2]

    def _moves(self) -> list[RestToRestMove | None]:
        """One move per UGV (None: it stays); every problem named at once."""
        v, problems, directions = self.values, [], []
        for i in range(1, self.robots + 1):
            robot = robot_name(i)
            direction = (float(v[f"{robot}.direction_x"]), float(v[f"{robot}.direction_y"]))
            if direction != (0.0, 0.0) and not abs(np.hypot(*direction) - 1.0) <= 1e-9:
                problems.append(f"{robot}.direction_x, {robot}.direction_y = {direction}: must be a unit vector, or 0, 0")
            directions.append(direction)
        try:
            template = RestToRestMove((1.0, 0.0), float(v["amplitude"]), float(v["start"]), float(v["t_accel"]),
                                      float(v["t_coast"]))
        except ParameterError as error:
            problems += [p.replace("RestToRestMove.", "") for p in error.problems]
        if problems:
            raise ParameterError(problems)
        return [None if d == (0.0, 0.0) else replace(template, direction=d) for d in directions]

    def advance(self, t: float, dt: float) -> None:
        """Advance the model from t over dt [s] (Component.advance)."""
        pass  # the outputs are a function of time alone

    def compute_outputs(self) -> dict[str, Any]:
        """The outputs at the current time, by FMU variable name."""
        a = self._accelerations(self.event_time())  # piecewise constant: switch within tolerance
        outputs: dict[str, Any] = {}
        for i in range(self.robots):
            robot = robot_name(i + 1)
            outputs.update({f"{robot}.ax": float(a[i, 0]), f"{robot}.ay": float(a[i, 1]), f"{robot}.alpha": 0.0})
        return outputs

    def internal_state(self) -> Any:
        """The model's own state, as plain data (for FMU get/set state)."""
        return None

    def restore_internal(self, internal: Any) -> None:
        """Go back to a state internal_state returned."""
        pass
