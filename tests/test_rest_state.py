"""One rest-state search: BalloonPlant.fmu (native C) and cosim.equilibrium (Python) run the same root finder
(src/cosim/csrc/rest_state.c) and find the same rest states over a grid of geometries, or refuse the same starts.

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
