"""The FMUs built per robot count, and what a build for n robots calls them.

BalloonPlant, Mpc and Profile have variables for every robot (ugv1.* .. ugvN.*), so
their build is for one robot count n (``python -m fmus.build --robots N``, ``cosim
build --robots N``). For the default count (cosim.parameters.N_UGV, the paper's
three) they keep their names; for another n the count is appended to the model
identifier and the file name (``BalloonPlant6.fmu``, ``Mpc6.fmu``), so FMUs for
different counts can sit in one folder and a scenario names the one it needs.
Ugv, UgvSerialBridge and Wind do not depend on the count.
"""

from __future__ import annotations

import re

from cosim.parameters import N_UGV, ROBOT_COUNTS, check_robot_count

#: The FMUs whose variables name every robot: built for one robot count.
PER_ROBOT_COUNT: tuple[str, ...] = ("BalloonPlant", "Mpc", "Profile")


def fmu_identifier(name: str, robots: int = N_UGV) -> str:
    """The model identifier (and file stem) of FMU ``name`` built for ``robots`` robots."""
    check_robot_count(robots)
    return name if name not in PER_ROBOT_COUNT or robots == N_UGV else f"{name}{robots}"


def robot_count_of(file_name: str) -> int | None:
    """The robot count an FMU file name (``Mpc6.fmu``, ``BalloonPlant.fmu``) was built for; None for an FMU
    that does not depend on the count, or a name no build of this project makes."""
    match = re.fullmatch(r"(?P<name>[A-Za-z]+?)(?P<robots>\d*)\.fmu", file_name)
    if match is None or match["name"] not in PER_ROBOT_COUNT:
        return None
    robots = int(match["robots"]) if match["robots"] else N_UGV
    return robots if robots in ROBOT_COUNTS and fmu_identifier(match["name"], robots) + ".fmu" == file_name else None
