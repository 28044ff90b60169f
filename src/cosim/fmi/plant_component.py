"""BalloonPlant: balloon + payload + n robot tethers (n = 3, or the build's --robots), as an FMU core.

Inputs   ugv{i}.x, .y [m], .vx, .vy [m/s], .ax, .ay [m/s2] (i = 1..n), wind.vx/vy/vz [m/s]
Outputs  every plant signal (cosim.plant.PlantModel.output_names): balloon and payload
         pose and rates, payload swing angles and rates, tensions, stretches
Params   env.*, balloon.*, payload.*, tether.* (cosim.parameters), integrator.max_substep [s],
         integrator.expected_step [s]

Within a step the UGVs are extrapolated at the acceleration they report at
its start. The plant starts at the static equilibrium for the UGV positions
it has when initialised; if the first step sees other positions (a master
that sets inputs only after initialisation), it restarts from the
equilibrium of those.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np

from ..equilibrium import EquilibriumSolver, limit_problems
from ..errors import EquilibriumError, ParameterError
from ..integrators import DEFAULT_MAX_SUBSTEP, Stepper, extrapolate_ugv
from ..parameters import (ENV_FIELDS, EARTH_LAB, N_UGV, BalloonParams, PayloadParams, PhysicalLimits, PlantParams,
                          TetherParams, check_robot_count)
from ..plant import STATE_NAMES, UGV_FIELDS, WIND_NAMES, PlantModel, signal_info, ugv_input_names
from ..simulate import ring_positions
from ..parameters import build_parameters
from .component import Component, StepError
from .variables import Variable, parameter_variables

EXPECTED_STEP = 0.05  # [s]: the paper robots' command period (20 Hz)

#: Default UGV ring radius [m] of the input start values: the payload hangs ~0.43 m above ground.
DEFAULT_RING_RADIUS = 3.5
#: A state beyond these bounds is taken as a diverged integration [m], [m/s].
POSITION_BOUND, SPEED_BOUND = 1e3, 1e2
#: The most RK4 sub-steps one doStep takes (about a second of computing).
MAX_SUBSTEPS = 10_000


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
        Variable("integrator.max_substep", "parameter", "longest internal RK4 sub-step", "s", DEFAULT_MAX_SUBSTEP),
        Variable("integrator.expected_step", "parameter", "communication step the integrator is built for at "
                 "initialisation (others work; their first step builds it, ~60 ms)", "s", EXPECTED_STEP),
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


class PlantComponent(Component):
    """The plant behind BalloonPlant.fmu."""

    def __init__(self, robots: int = N_UGV) -> None:
        self.robots = check_robot_count(robots)
        super().__init__(plant_variables(robots))
        self._ugv_names = ugv_input_names(robots)
        self.model: PlantModel | None = None
        self._x: np.ndarray | None = None
        self._equilibrium_xy: np.ndarray | None = None
        self._output_ugv: np.ndarray | None = None  # UGV inputs extrapolated to the step end
        self._steps_taken = 0

    def plant_params(self) -> tuple[PlantParams, float]:
        """PlantParams and the longest sub-step [s] from the parameter values.

        Raises ParameterError naming every bad FMU variable at once.
        """
        v = self.values

        def group(prefix: str) -> dict[str, Any]:
            return {
                var.name.split(".", 1)[1]: v[var.name]
                for var in self.variables
                if var.causality == "parameter" and var.name.startswith(prefix + ".")
            }

        env, balloon, payload, tethers, limits, max_substep, expected_step = build_parameters(
            [
                ("Environment", "env", lambda: replace(EARTH_LAB, name="fmu", **group("env"))),
                ("BalloonParams", "balloon", lambda: BalloonParams(**group("balloon"))),
                ("PayloadParams", "payload", lambda: PayloadParams(**group("payload"))),
                ("TetherParams", "tether", lambda: TetherParams(count=self.robots, **group("tether"))),
                ("PhysicalLimits", "limits", lambda: PhysicalLimits(**group("limits"))),
                ("integrator", "integrator", lambda: _positive("integrator.max_substep", v)),
                ("integrator", "integrator", lambda: _positive("integrator.expected_step", v)),
            ]
        )
        (params,) = build_parameters([("BalloonParams", "balloon", lambda: PlantParams(env, balloon, payload, tethers, limits))])
        return params, max_substep, expected_step

    def setup(self) -> None:
        """Validate the parameters and build the model (ParameterError listing every problem)."""
        params, max_substep, expected_step = self.plant_params()
        self.model = PlantModel(params)
        self._stepper = Stepper(self.model.rhs, max_substep)
        self._stepper.prepare(expected_step)  # a real-time run's first step is not late by the build
        self._solver = EquilibriumSolver(self.model)
        self._x = None
        try:
            self._start_at_equilibrium()
        except StepError as error:  # a non-finite UGV input: no start can be made from it
            raise ParameterError([f"the start: {error}"]) from None
        except EquilibriumError as error:
            raise ParameterError([f"the start at the UGV positions {self._start_xy().tolist()} m: {error}"]) from None

    def _ugv_vector(self) -> np.ndarray:
        return np.array(self.inputs(self._ugv_names))

    def _wind(self) -> np.ndarray:
        return np.array(self.inputs(list(WIND_NAMES)))

    def longest_step(self) -> float:
        """MAX_SUBSTEPS RK4 sub-steps of integrator.max_substep [s] (a longer doStep would hold the host for minutes)."""
        return MAX_SUBSTEPS * self._stepper.max_substep if self.initialized else math.inf

    def _start_xy(self) -> np.ndarray:
        return np.round(self._raw_ugv().reshape(-1, len(UGV_FIELDS))[:, 0:2], 4)

    def _start_at_equilibrium(self) -> None:
        xy = self._ugv_vector().reshape(-1, len(UGV_FIELDS))[:, 0:2]
        self._x = self._solver.solve(xy, self._wind()).x
        self._equilibrium_xy = xy

    def on_input_set(self, name: str) -> None:
        """An input changed: note that the outputs must be recomputed."""
        self._output_ugv = None

    def advance(self, t: float, dt: float) -> None:
        """Advance the model from t over dt [s] (Component.advance)."""
        ugv, wind = self._ugv_vector(), self._wind()
        if self._steps_taken == 0 and not self._start_from(ugv, t):
            return
        x_next = self._stepper.advance(self._x, ugv, wind, dt)
        self._check_diverged(x_next, t, dt)
        ugv_end = np.asarray(extrapolate_ugv(ugv, dt)).ravel()
        self._check_physical(x_next, ugv_end, wind, t + dt)
        self._x = x_next
        self._output_ugv = ugv_end
        self._steps_taken += 1

    def _check_physical(self, x: np.ndarray, ugv: np.ndarray, wind: np.ndarray, t_end: float) -> None:
        """StepError naming the first quantity beyond the physical limits (cosim.equilibrium.limit_problems)."""
        outputs = dict(zip(self.model.output_names, np.asarray(self.model.outputs(x, ugv, wind)).ravel().tolist()))
        problems = limit_problems(self.model, x, outputs, ugv.reshape(-1, len(UGV_FIELDS))[:, 0:2])
        if problems:
            raise StepError(f"non-physical state at t = {t_end:.6g} s: {'; '.join(problems)}")

    def _start_from(self, ugv: np.ndarray, t: float) -> bool:
        """Before the first step: restart from the equilibrium of the UGV positions now received.

        A master that sets no inputs during initialisation may send placeholders
        (fmpy.ssp sends zeros at its first step). If the UGVs all stand on one
        point (a degenerate formation, e.g. all zeros) or their positions admit
        no equilibrium, the plant holds its state (a warning is logged) and
        starts once they do.
        """
        xy = ugv.reshape(-1, 6)[:, 0:2]
        if self._x is not None and np.allclose(xy, self._equilibrium_xy, atol=1e-12):
            return True
        if np.ptp(xy, axis=0).max() == 0.0:
            self.warnings.append(f"t = {t:.6g} s: holding the start state: all UGV inputs stand on one point {xy[0].tolist()}")
            return False
        try:
            self._start_at_equilibrium()
            return True
        except EquilibriumError as error:
            raise StepError(f"t = {t:.6g} s: the UGV positions first received, {np.round(xy, 4).tolist()} m, "
                            f"admit no start: {error}") from None

    def _check_diverged(self, x: np.ndarray, t: float, dt: float) -> None:
        bounds = np.r_[np.full(9, POSITION_BOUND), np.full(9, SPEED_BOUND)]
        bad = ~np.isfinite(x) | (np.abs(x) > bounds)
        if bad.any():
            k = int(np.argmax(bad))
            raise StepError(
                f"integration diverged from t = {t:.6g} s to {t + dt:.6g} s: {STATE_NAMES[k]} = {float(x[k])!r} "
                f"(finite and |value| <= {bounds[k]:g} required); reduce integrator.max_substep or check the inputs"
            )

    def compute_outputs(self) -> dict[str, float]:
        """The outputs at the current time, by FMU variable name."""
        if self._x is None:
            return {}
        ugv = self._output_ugv if self._output_ugv is not None else np.nan_to_num(self._raw_ugv())
        values = np.asarray(self.model.outputs(self._x, ugv, np.nan_to_num(self._raw_wind()))).ravel()
        return dict(zip(self.model.output_names, values.tolist()))

    def _raw_ugv(self) -> np.ndarray:
        return np.array([float(self.values[n]) for n in self._ugv_names])

    def _raw_wind(self) -> np.ndarray:
        return np.array([float(self.values[n]) for n in WIND_NAMES])

    def internal_state(self) -> Any:
        """The model's own state, as plain data (for FMU get/set state)."""
        return {
            "x": None if self._x is None else self._x.tolist(),
            "equilibrium_xy": None if self._equilibrium_xy is None else self._equilibrium_xy.tolist(),
            "output_ugv": None if self._output_ugv is None else self._output_ugv.tolist(),
            "steps_taken": self._steps_taken,
        }

    def restore_internal(self, internal: Any) -> None:
        """Go back to a state internal_state returned."""
        def array(key: str) -> np.ndarray | None:
            return None if internal[key] is None else np.array(internal[key])

        self._x = array("x")
        self._equilibrium_xy = array("equilibrium_xy")
        self._output_ugv = array("output_ugv")
        self._steps_taken = internal["steps_taken"]


def _positive(name: str, values: dict) -> float:
    value = values[name]
    if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
        raise ParameterError([f"{name} = {value!r}: must be a finite number > 0"])
    return float(value)

