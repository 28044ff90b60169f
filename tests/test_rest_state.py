"""One rest-state search: BalloonPlant.fmu (native C) and cosim.equilibrium (Python) run the same C (the root
finder src/cosim/csrc/rest_state.c, the decisions and the search src/cosim/csrc/rest_search.c) and find the same
rest states over a grid of geometries, or refuse the same starts in the same words.

The grid: tethers 3.8-4.2 m, payload strings 0.9-1.1 m, robot rings 3.5-4.1 m, 3 to 6 robots, each ring regular
and also irregular (the coordinates rounded to 0.1 mm, as a scenario file writes them, and one robot moved
out: the native search refused such starts, a Levenberg-Marquardt damping scaled by J'J's largest entry,
while scipy found them). The rest state is compared through the
plant's outputs at t = 0 (positions, attitudes, tensions) against the Python solution of the same geometry.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from cosim.equilibrium import EquilibriumSolver
from cosim.errors import EquilibriumError
from cosim.parameters import PayloadParams, PlantParams, TetherParams
from cosim.plant import PlantModel
from cosim.rest_state import find_root
from orchestrator.errors import FmuCallError
from orchestrator.fmu import Fmu

TETHERS = (3.8, 3.95, 4.2)  # [m]
STRINGS = (0.9, 1.05, 1.1)  # [m]
RINGS = (3.5, 3.95, 4.1)  # [m]
#: Outputs compared [m, rad, N]; the rest states agree to the search's tolerance.
COMPARED = ("balloon.x", "balloon.y", "balloon.z", "balloon.phi", "balloon.theta", "balloon.psi", "payload.x",
            "payload.y", "payload.z", "ground.normal_force")
AGREE = 1e-7


def formation(robots: int, radius: float, irregular: bool) -> np.ndarray:
    """Robots on a ring about the origin, robot 1 on +x; irregular: rounded to 0.1 mm and robot 2 moved out,
    by 5 cm with three robots, by 1 mm with more (their stiff tethers then share the load unevenly: moved
    5 cm, the tether opposite goes slack, and both searches rightly refuse the start)."""
    angles = 2 * np.pi * np.arange(robots) / robots
    xy = radius * np.column_stack([np.cos(angles), np.sin(angles)])
    if irregular:
        xy = np.round(xy, 4)
        xy[1] *= 1.0 + (0.05 if robots == 3 else 0.001) / radius
    return xy


def native_rest_state(fmu: Fmu, xy: np.ndarray, tether: float, string: float) -> dict | str:
    """The native plant's outputs at t = 0 for robots standing at ``xy``, or its refusal's text."""
    instance = fmu.instantiate("plant")
    values = {"tether.length": tether, "payload.tether_length": string}
    for i, (x, y) in enumerate(xy, start=1):
        values.update({f"ugv{i}.x": float(x), f"ugv{i}.y": float(y)})
    try:
        instance.set_values(values)
        instance.setup_experiment(0.0)
        instance.enter_initialization_mode()
        instance.exit_initialization_mode()
        outputs = instance.get_values([*COMPARED, *(f"tether{i}.tension" for i in range(1, len(xy) + 1))])
        instance.terminate()
        return outputs
    except FmuCallError as refusal:
        return str(refusal)
    finally:
        instance.free()


@pytest.mark.parametrize("robots", [3, 4, 5, 6])
def test_native_and_python_find_the_same_rest_states_on_the_grid(fmus_for_robots, robots):
    fmu = Fmu(fmus_for_robots(robots)["BalloonPlant"])
    found = refused = 0
    try:
        for tether, string in itertools.product(TETHERS, STRINGS):
            params = PlantParams(tethers=TetherParams(length=tether, count=robots),
                                 payload=PayloadParams(tether_length=string))
            solver = EquilibriumSolver(PlantModel(params))
            for radius, irregular in itertools.product(RINGS, (False, True)):
                xy = formation(robots, radius, irregular)
                case = f"{robots} robots, tether {tether} m, string {string} m, ring {radius} m, irregular {irregular}"
                native = native_rest_state(fmu, xy, tether, string)
                try:
                    python = solver.solve(xy).outputs
                except EquilibriumError as error:
                    assert isinstance(native, str), f"{case}: Python refused ({error}), the native plant did not"
                    refused += 1
                    continue
                assert not isinstance(native, str), f"{case}: the native plant refused ({native}), Python did not"
                for name in native:
                    assert native[name] == pytest.approx(python[name], abs=AGREE), f"{case}: {name}"
                found += 1
    finally:
        fmu.cleanup()
    assert found >= 0.8 * (found + refused)  # the grid is mostly inside the tethers' reach


def test_the_search_is_the_compiled_c_and_reports_a_failed_residual():
    # r(z) = z^2 - 2 from z = 1: the positive root sqrt(2), to the search's tolerance
    root = find_root(lambda z: (z**2 - 2.0, np.diag(2.0 * z)), np.array([1.0]))
    assert root is not None and root[0] == pytest.approx(math.sqrt(2.0), abs=1e-8)
    assert find_root(lambda z: (z**2 + 1.0, np.diag(2.0 * z)), np.array([1.0])) is None  # no real root

    def broken(z):
        raise ValueError("not finite")

    assert find_root(broken, np.array([1.0])) is None  # an exception becomes a failed search, not a crash


@pytest.mark.parametrize("case, xy", [
    ("two robots on one spot", [[3.95, 0.0], [3.95, 0.1], [-1.975, -3.42]]),
    ("the anchors' order reversed", [[3.95, 0.0], [-1.975, -3.42], [-1.975, 3.42]]),
    ("a robot beyond the tethers' reach", [[3.95, 0.0], [-1.975, 3.42], [-9.0, -3.42]]),
])
def test_native_and_python_refuse_a_start_in_the_same_words(fmus_for_robots, case, xy):
    """The decisions are one C implementation (csrc/rest_search.c): every problem the Python search names is in
    the native plant's refusal, word for word and number for number."""
    fmu = Fmu(fmus_for_robots(3)["BalloonPlant"])
    try:
        native = native_rest_state(fmu, np.array(xy), 4.0, 1.0)
    finally:
        fmu.cleanup()
    params = PlantParams(tethers=TetherParams(length=4.0), payload=PayloadParams(tether_length=1.0))
    with pytest.raises(EquilibriumError) as refused:
        EquilibriumSolver(PlantModel(params)).solve(np.array(xy))
    problems = str(refused.value).removeprefix("no taut static equilibrium: ").split("; ")
    assert isinstance(native, str) and problems, case
    for problem in problems:
        assert problem in native, f"{case}: {problem!r} not in the native refusal {native!r}"


def test_the_rest_state_decisions_are_the_compiled_c():
    """cosim.rest_state's start_problems, limit_problems and rest_search call csrc/rest_search.c: a toy model's
    search finds its root, a refused state is named, and a model that raises fails the search loudly."""
    from cosim.errors import CosimError
    from cosim.rest_state import RestLimits, limit_problems, rest_search

    limits = RestLimits(0.25, 100.0, 0.05, 4.0, 0.9)
    # one robot, c = [bottom height, clearance, outward], ts = [tension, stretch]
    assert limit_problems(1, np.array([0.5, 1.0, 1.0]), np.array([5.0, 0.001]), limits, True) == []
    assert limit_problems(1, np.array([-0.1, 1.0, 1.0]), np.array([0.0, 0.001]), limits, True) == [
        "balloon below the ground: its bottom at z = -0.100 m", "tether1 slack (0 N)"]

    def examine(z):
        return 0.0, np.array([0.5, 1.0, 1.0]), np.array([5.0, 0.001])

    square = (lambda z: (z**2 - 2.0, np.diag(2.0 * z)), lambda z: (z**2 - 3.0, np.diag(2.0 * z)))
    z, rejected = rest_search(1, 1, lambda turns: np.array([1.0]), square, examine, limits)
    assert z is not None and z[0] == pytest.approx(math.sqrt(2.0), abs=1e-8) and rejected == ""
    with pytest.raises(CosimError, match="ValueError: broken"):
        rest_search(1, 1, lambda turns: (_ for _ in ()).throw(ValueError("broken")), square, examine, limits)
