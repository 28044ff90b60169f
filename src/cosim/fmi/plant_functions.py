"""BalloonPlant.fmu's computations as CasADi Functions of the FMU's parameters, for the native build.

The model (cosim.plant.PlantModel), the integrator (cosim.integrators) and the
rest-state search (cosim.equilibrium.EquilibriumSolver) are built here from a
PlantParams whose Real FMU parameters are symbols (cosim.symbolic), so every
Function takes them as its last input ``p`` in the order PLANT_FMU_PARAMETERS.
One set per
tether model ('elastic', 'rigid': a string parameter, so a structural choice).
"""

from __future__ import annotations

import casadi as ca

from ..equilibrium import EquilibriumSolver
from ..integrators import accumulating_substep, extrapolate_ugv
from ..parameters import PlantParams, TetherParams
from ..plant import PlantModel
from ..symbolic import symbolic_copy
from ..parameters import N_UGV
from .plant_variables import plant_variables

#: FMU name prefix -> PlantParams field.
GROUPS: dict[str, str] = {"env": "environment", "balloon": "balloon", "payload": "payload", "tether": "tethers",
                          "limits": "limits"}


def plant_fmu_parameters(robots: int = N_UGV) -> tuple[str, ...]:
    """The Real model parameters of BalloonPlant.fmu (not integrator.*), in the order of the input p."""
    return tuple(v.name for v in plant_variables(robots)
                 if v.causality == "parameter" and v.type == "Real" and v.name.split(".")[0] in GROUPS)


def symbolic_plant(tether_model: str, robots: int = N_UGV) -> tuple[PlantParams, ca.SX]:
    """PlantParams for ``robots`` tethers with every FMU model parameter a symbol, and the vector p of those symbols."""
    base = PlantParams(tethers=TetherParams(model=tether_model, count=robots))
    names = plant_fmu_parameters(robots)
    by_group: dict[str, list[str]] = {prefix: [] for prefix in GROUPS}
    for name in names:
        prefix, field_name = name.split(".", 1)
        by_group[prefix].append(field_name)
    symbols: dict[str, ca.SX] = {}
    params = object.__new__(PlantParams)
    for prefix, attribute in GROUPS.items():
        made: list[ca.SX] = []
        group = symbolic_copy(getattr(base, attribute), by_group[prefix], prefix, made)
        symbols.update({f"{prefix}.{f}": s for f, s in zip(by_group[prefix], made)})
        object.__setattr__(params, attribute, group)
    return params, ca.vertcat(*(symbols[name] for name in names))


def renamed(function: ca.Function, name: str) -> ca.Function:
    """The same SX Function under another name (C symbols must be unique in one library)."""
    inputs = function.sx_in()
    return ca.Function(name, inputs, function.call(inputs), function.name_in(), function.name_out())


def plant_fmu_functions(robots: int = N_UGV) -> list[ca.Function]:
    """Every Function the native BalloonPlant.fmu for ``robots`` robots calls, for both tether models
    (names plant_<model>_*)."""
    functions = []
    for variant in ("elastic", "rigid"):
        params, p = symbolic_plant(variant, robots)
        model = PlantModel(params, p)
        solver = EquilibriumSolver(model)
        prefix = f"plant_{variant}"
        functions += [
            accumulating_substep(model.rhs, f"{prefix}_substep"),
            renamed(model.outputs, f"{prefix}_outputs"),
            renamed(solver.residuals["hanging"], f"{prefix}_hanging"),
            renamed(solver.residuals["resting"], f"{prefix}_resting"),
            renamed(solver.guess, f"{prefix}_guess"),
            renamed(model.clearances, f"{prefix}_clearances"),
        ]
        if variant == "elastic":
            functions.append(renamed(model.start_geometry, "plant_start_geometry"))
    ugv0, dt = ca.SX.sym("ugv0", 6 * robots), ca.SX.sym("dt")
    functions.append(ca.Function("plant_extrapolate", [ugv0, dt], [extrapolate_ugv(ugv0, dt)], ["ugv0", "dt"], ["ugv"]))
    return functions
