"""Profile.fmu's variables: feed-forward UGV accelerations, from rest-to-rest moves or a table (fmus/native/c/profile.c).

Outputs  ugv{i}.ax, ugv{i}.ay [m/s2], ugv{i}.alpha [rad/s2] (always 0), i = 1..n (n = 3, or the build's
         --robots): the same names
         as Mpc.fmu's outputs, for the Ugv inputs ax, ay, alpha
Params   mode: 'moves' or 'table'.
         moves (cosim.profiles.RestToRestMove, the paper's validation experiments): amplitude
         [m/s2], start, t_accel, t_coast [s] shared by all UGVs, ugv{i}.direction_x/_y (a unit
         vector, or 0, 0 for a UGV that stays);
         table (fmus/native/c/profile.c): table (rows 't a1x a1y ... anx any'),
         table.quantity: 'acceleration' (held between rows) or 'velocity' (linear; its slope)

The output published at the end of a step is the acceleration at that time, which a Jacobi
master hands to the UGVs for the next step: a piecewise-constant profile with its switching
times on the step grid is applied exactly.
"""

from __future__ import annotations

from ..parameters import N_UGV, NON_NEGATIVE, POSITIVE
from ..robot_layout import COMMAND, COMMAND_MEANING, UNITS, robot_name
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
