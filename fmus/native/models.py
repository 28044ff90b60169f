"""The native FMUs: which variables, which generated functions, which C model file each has."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from cosim.fmi.bridge_variables import bridge_variables
from cosim.fmi.plant_variables import plant_variables
from cosim.fmi.plant_functions import plant_fmu_functions, plant_fmu_parameters
from cosim.fmi.profile_variables import profile_variables
from cosim.fmi.ugv_variables import ugv_variables
from cosim.fmi.wind_variables import wind_variables
from cosim.parameters import N_UGV, PlantParams, TetherParams
from cosim.plant import WIND_NAMES, PlantModel, ugv_input_names
from cosim.ugv import UGV_FMU_OUTPUTS, UGV_FMU_PARAMETERS, UGV_INPUT_NAMES, ugv_fmu_functions
from cosim.profiles import move_parameters, profile_fmu_functions
from cosim.rest_state import SOURCE_FOLDER as REST_STATE_FOLDER
from cosim.wheels import WHEEL_SUBSTEP, WHEELED_STATE_SIZE
from cosim.wind import WIND_FMU_PARAMETERS, wind_fmu_functions
from generate import NativeModel

#: The rest-state search and its decisions, written once in the model library (cosim.rest_state) and compiled into
#: the plant.
REST_STATE_SOURCES = tuple(REST_STATE_FOLDER / name for name in ("rest_state.c", "rest_state.h", "rest_search.c",
                                                                 "rest_search.h"))
#: The wire protocol, written once for both ends of the link: the robot's firmware/core, compiled into the bridge
#: (fmus/native/protocol links to it, so that the package carries it).
PROTOCOL_FOLDER = Path(__file__).resolve().parent / "protocol"
PROTOCOL_SOURCES = (PROTOCOL_FOLDER / "ugv_protocol.c", PROTOCOL_FOLDER / "ugv_protocol.h")


def ugv_native(robots: int = N_UGV) -> NativeModel:
    """Ugv.fmu: cosim.ugv.ugv_fmu_functions compiled, over fmus/native/c/ugv.c (one robot, whatever ``robots``)."""
    functions = ugv_fmu_functions()
    return NativeModel(
        identifier="Ugv",
        description="Mecanum-wheel UGV: accelerations in, pose, velocity and wheel speed references out; the "
                    "paper's CKM or its chain down to the wheels (native: generated C)",
        variables=tuple(ugv_variables()),
        functions=tuple(functions[name] for name in ("ugv_start", "ugv_step", "ugv_outputs", "ugv_wheels_start",
                                                     "ugv_wheels_substep", "ugv_wheels_outputs", "ugv_hold",
                                                     "ugv_wheels_hold")),
        c_file="ugv.c",
        state_size=WHEELED_STATE_SIZE,
        constants={"WHEEL_SUBSTEP": WHEEL_SUBSTEP},
        vectors={"P": UGV_FMU_PARAMETERS, "U": UGV_INPUT_NAMES, "Y": UGV_FMU_OUTPUTS},
    )


def plant_native(robots: int = N_UGV) -> NativeModel:
    """BalloonPlant.fmu for ``robots`` robots: cosim.fmi.plant_functions compiled, over fmus/native/c/plant.c."""
    outputs = tuple(PlantModel(PlantParams(tethers=TetherParams(count=robots))).output_names)
    return NativeModel(
        identifier="BalloonPlant",
        description=f"Helium balloon with suspended payload held by {robots} UGV tethers (native: generated C, "
                    "RK4 sub-steps)",
        variables=tuple(plant_variables(robots)),
        functions=tuple(plant_fmu_functions(robots)),
        c_file="plant.c",
        library_sources=REST_STATE_SOURCES,
        state_size=18 + 8 * robots + 4,
        constants={"N_ROBOTS": robots, "Y_TETHER_TENSION": outputs.index("tether1.tension"),
                   "Y_GROUND_NORMAL_FORCE": outputs.index("ground.normal_force")},
        vectors={"P": plant_fmu_parameters(robots), "UGV": tuple(ugv_input_names(robots)), "WIND": WIND_NAMES,
                 "Y": outputs},
        build_parameters={"robots": robots},
    )


def bridge_native(robots: int = N_UGV) -> NativeModel:
    """UgvSerialBridge.fmu: a robot over a serial link or TCP (fmus/native/c/bridge.c, the protocol of
    firmware/core), with Ugv.fmu's variables; one robot, whatever ``robots``."""
    functions = ugv_fmu_functions()
    return NativeModel(
        identifier="UgvSerialBridge",
        description="A robot over a serial link or TCP in place of Ugv.fmu: its wheel-speed references out, its "
                    "measured wheel speeds back (docs/protocol.md; native: C)",
        variables=tuple(bridge_variables()),
        functions=tuple(functions[name] for name in ("ugv_start", "ugv_outputs", "ugv_saturate", "ugv_wheel_speeds",
                                                     "ugv_odometry_step")),
        c_file="bridge.c",
        library_sources=PROTOCOL_SOURCES,
        state_size=21,
        vectors={"P": UGV_FMU_PARAMETERS, "U": UGV_INPUT_NAMES, "Y": UGV_FMU_OUTPUTS},
    )


def wind_native(robots: int = N_UGV) -> NativeModel:
    """Wind.fmu: cosim.wind.wind_fmu_functions compiled, over fmus/native/c/wind.c (its normal numbers too; it has
    no robots, whatever ``robots``)."""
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


def profile_native(robots: int = N_UGV) -> NativeModel:
    """Profile.fmu for ``robots`` robots: cosim.profiles.profile_fmu_functions compiled, and its table read, by
    fmus/native/c/profile.c."""
    variables = tuple(profile_variables(robots))
    return NativeModel(
        identifier="Profile",
        description=f"Feed-forward accelerations of {robots} UGVs: the paper's rest-to-rest moves or a table "
                    "(native: generated C)",
        variables=variables,
        functions=(profile_fmu_functions(robots)["profile_moves"],),
        c_file="profile.c",
        state_size=2,
        constants={"COSIM_MAX_STRING": 1 << 20, "N_ROBOTS": robots},  # the table is a whole log: up to 1 MiB of text
        vectors={"P": move_parameters(robots), "Y": tuple(v.name for v in variables if v.causality == "output")},
        build_parameters={"robots": robots},
    )


NATIVE_MODELS: dict[str, Callable[[], NativeModel]] = {"Ugv": ugv_native, "BalloonPlant": plant_native,
                                                       "Wind": wind_native, "Profile": profile_native,
                                                       "UgvSerialBridge": bridge_native}
