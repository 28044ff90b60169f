"""The native FMUs: which variables, which generated functions, which C model file each has."""

from __future__ import annotations

from collections.abc import Callable

from cosim.fmi.plant_component import plant_variables
from cosim.parameters import N_UGV
from cosim.fmi.plant_functions import plant_fmu_functions, plant_fmu_parameters
from cosim.fmi.profile_component import profile_variables
from cosim.fmi.ugv_component import ugv_variables
from cosim.fmi.wind_component import wind_variables
from cosim.parameters import PlantParams
from cosim.plant import WIND_NAMES, PlantModel, ugv_input_names
from cosim.ugv import UGV_FMU_OUTPUTS, UGV_FMU_PARAMETERS, UGV_INPUT_NAMES, ugv_fmu_functions
from cosim.profiles import MOVE_PARAMETERS, profile_fmu_functions
from cosim.wheels import WHEEL_SUBSTEP, WHEELED_STATE_SIZE
from cosim.wind import WIND_FMU_PARAMETERS, wind_fmu_functions
from generate import NativeModel


def ugv_native() -> NativeModel:
    """Ugv.fmu: cosim.ugv.ugv_fmu_functions compiled, over fmus/native/c/ugv.c."""
    functions = ugv_fmu_functions()
    return NativeModel(
        identifier="Ugv",
        description="Mecanum-wheel UGV: accelerations in, pose, velocity and wheel speed references out; the "
                    "paper's CKM or its chain down to the wheels (native: generated C)",
        variables=tuple(ugv_variables()),
        functions=tuple(functions[name] for name in ("ugv_start", "ugv_step", "ugv_outputs", "ugv_wheels_start",
                                                     "ugv_wheels_substep", "ugv_wheels_outputs")),
        c_file="ugv.c",
        state_size=WHEELED_STATE_SIZE,
        constants={"WHEEL_SUBSTEP": WHEEL_SUBSTEP},
        vectors={"P": UGV_FMU_PARAMETERS, "U": UGV_INPUT_NAMES, "Y": UGV_FMU_OUTPUTS},
    )


def plant_native() -> NativeModel:
    """BalloonPlant.fmu: cosim.fmi.plant_functions compiled, over fmus/native/c/plant.c."""
    outputs = tuple(PlantModel(PlantParams()).output_names)
    return NativeModel(
        identifier="BalloonPlant",
        description="Helium balloon with suspended payload held by three UGV tethers (native: generated C, "
                    "RK4 sub-steps)",
        variables=tuple(plant_variables()),
        functions=tuple(plant_fmu_functions()),
        c_file="plant.c",
        state_size=18 + 8 * N_UGV + 4,
        constants={"N_ROBOTS": N_UGV, "Y_TETHER_TENSION": outputs.index("tether1.tension"),
                   "Y_GROUND_NORMAL_FORCE": outputs.index("ground.normal_force")},
        vectors={"P": plant_fmu_parameters(), "UGV": tuple(ugv_input_names(N_UGV)), "WIND": WIND_NAMES, "Y": outputs},
    )


def wind_native() -> NativeModel:
    """Wind.fmu: cosim.wind.wind_fmu_functions compiled, over fmus/native/c/wind.c (its normal numbers too)."""
    functions = wind_fmu_functions()
    return NativeModel(
        identifier="Wind",
        description="Steady wind plus seeded first-order (Dryden-type) gusts (native: generated C)",
        variables=tuple(wind_variables()),
        functions=tuple(functions[name] for name in ("wind_start", "wind_step", "wind_outputs")),
        c_file="wind.c",
        state_size=5,
        vectors={"P": WIND_FMU_PARAMETERS, "Y": WIND_NAMES},
    )


def profile_native() -> NativeModel:
    """Profile.fmu: cosim.profiles.profile_fmu_functions compiled, and its table read, by fmus/native/c/profile.c."""
    variables = tuple(profile_variables())
    return NativeModel(
        identifier="Profile",
        description="Feed-forward UGV accelerations: the paper's rest-to-rest moves or a table (native: generated C)",
        variables=variables,
        functions=(profile_fmu_functions()["profile_moves"],),
        c_file="profile.c",
        state_size=2,
        constants={"COSIM_MAX_STRING": 1 << 20},  # the table is a whole log: up to 1 MiB of text
        vectors={"P": MOVE_PARAMETERS, "Y": tuple(v.name for v in variables if v.causality == "output")},
    )


NATIVE_MODELS: dict[str, Callable[[], NativeModel]] = {"Ugv": ugv_native, "BalloonPlant": plant_native,
                                                       "Wind": wind_native, "Profile": profile_native}
