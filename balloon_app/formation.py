"""Robot formations from a few numbers: a scenario's ``[formation]`` table becomes its robots ugv1 .. ugvN
(registered with the engine as ModelLibrary.component_generators["formation"]).

    counts = { robots = 3 }
    [formation]
    radius = 3.95          # [m]: a ring around the origin ...
    start_angle = 0.0      # [deg] of ugv1, counterclockwise from +x; the others follow 360/N deg apart
    # poses = [[3.95, 0.0], [-1.975, 3.4209], ...]   # ... or a table of start positions [m] instead
    fmu = "Ugv.fmu"        # optional (default Ugv.fmu)
    parameters = { a_max = 0.5 }   # optional: set on every robot

The count is the scenario's ``counts.robots`` (or ``count = N`` in the table). Robot i gets x0, y0 (its start
position) and the common parameters; a scenario's own [components.ugvI] table may override any of them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from orchestrator.errors import ScenarioError
from cosim.robot_layout import robot_name

KEYS = {"count", "radius", "start_angle", "poses", "fmu", "parameters"}
DEFAULT_FMU = "Ugv.fmu"


def formation(table: Any, counts: Mapping[str, int], where: str) -> dict[str, dict]:
    """The robots' component tables (module docstring); ScenarioError naming the bad entry."""
    if not isinstance(table, dict):
        raise ScenarioError(f"{where}: must be a table (radius and start_angle, or poses)")
    unknown = sorted(set(table) - KEYS)
    if unknown:
        raise ScenarioError(f"{where}: unknown key {unknown[0]!r} (allowed: {', '.join(sorted(KEYS))})")
    count = table.get("count", counts.get("robots"))
    if not isinstance(count, int) or isinstance(count, bool) or count < 1:
        raise ScenarioError(f"{where}: the robot count {count!r} (counts.robots, or count = N): must be a whole "
                            "number >= 1")
    positions = _positions(table, count, where)
    common = table.get("parameters", {})
    if not isinstance(common, dict):
        raise ScenarioError(f"{where}: parameters must be a table of name = value")
    fmu = str(table.get("fmu", DEFAULT_FMU))
    return {robot_name(i): {"fmu": fmu, "parameters": {**common, "x0": x, "y0": y}}
            for i, (x, y) in enumerate(positions, start=1)}


def _positions(table: dict, count: int, where: str) -> list[tuple[float, float]]:
    if "poses" in table:
        if "radius" in table or "start_angle" in table:
            raise ScenarioError(f"{where}: give either poses or radius and start_angle, not both")
        poses = table["poses"]
        if not (isinstance(poses, list) and len(poses) == count and all(
                isinstance(p, list) and len(p) == 2 and all(_number(v) for v in p) for p in poses)):
            raise ScenarioError(f"{where}: poses must list {count} positions [x, y] in metres, one per robot")
        return [(float(x), float(y)) for x, y in poses]
    radius, angle = table.get("radius"), table.get("start_angle", 0.0)
    if not (_number(radius) and radius > 0 and math.isfinite(radius)):
        raise ScenarioError(f"{where}: radius = {radius!r}: must be a finite number > 0 [m]")
    if not (_number(angle) and math.isfinite(angle)):
        raise ScenarioError(f"{where}: start_angle = {angle!r}: must be a finite number [deg]")
    from cosim.simulate import ring_positions  # the model library's ring (imported when a scenario needs it)

    return [(float(x), float(y)) for x, y in ring_positions(float(radius), count, math.radians(float(angle)))]


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)
