"""The native FMUs: which variables, which generated functions, which C model file each has."""

from __future__ import annotations

import math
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
from cosim.controller_status import ControllerStatus
from cosim.mpc.numerics import MPC_DEFINES, MPC_HEADERS, MPC_SOURCES
from cosim.parameters import UgvParams
from generate import NativeBuildError, NativeModel, c_identifier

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


#: The longest horizon (mpc.horizon) the native Mpc.fmu's state holds a plan for.
MPC_MAX_HORIZON = 50


def mpc_library_unit() -> str:
    """The MPC's C (src/cosim/csrc) as one translation unit, as cosim.mpc.numerics compiles it: its defines,
    then every source in order (the arena before DAQP: csrc/mpc_arena.h)."""
    defines = [f"#define {flag[2:].replace('=', ' ', 1)}" for flag in MPC_DEFINES]
    return "\n".join(["/* Generated by fmus/native/models.py: the MPC's C as one translation unit. */", *defines,
                      *(f'#include "{path.name}"' for path in MPC_SOURCES), ""])


def mpc_native(robots: int = N_UGV) -> NativeModel:
    """Mpc.fmu for ``robots`` robots, native: the MPC's sample and the baseline law of src/cosim/csrc over
    fmus/native/c/mpc.c, its model functions (MpcController.model_functions) generated as C."""
    from cosim.controllers.registry import CONTROLLERS
    from cosim.controllers.timing import COMPUTE_TIMES, STEP_TOLERANCE
    from cosim.fmi.controller_variables import (BALLOON_INPUTS, PAYLOAD_INPUTS, controller_variables, default_values,
                                                model_params)
    from cosim.mpc.qp import QP_SOLVERS
    from cosim.mpc.stall import STALL_RESPONSES
    from cosim.mpc.controller import (LENGTH_BAND, REST_RATE, RUNAWAY, SLACK_GROUND_SHARE, SLACK_MARGIN, MpcController,
                                      MpcSettings)
    from cosim.mpc.disturbance import RCOND
    from cosim.mpc.formation import MIN_RADIUS
    from cosim.mpc.prediction import DISTURBANCE_FIELDS
    from cosim.mpc.reach import STEEP_TETHER, geometry_function
    from cosim.presets import shared_values
    from cosim.robot_layout import COMMAND, MOTION, ROBOT_PREFIX, robot_name

    settings = MpcSettings(code_generation=False)
    defaults = default_values(robots)
    model = model_params(defaults, robots)
    controller = MpcController(model, UgvParams(a_max=defaults["a_max"]), settings)
    at, n = controller.model.layout, controller.n
    balloon = [name for name in BALLOON_INPUTS]
    swing, swing_rates = ["payload.phi", "payload.theta"], ["payload.dphi", "payload.dtheta"]
    full_state = (balloon[0:6] + swing + balloon[6:12] + swing_rates +
                  [f"{robot_name(i + 1)}.{f}" for i in range(n) for f in MOTION])
    if len(full_state) != at.size or not set(full_state) <= set(BALLOON_INPUTS) | set(PAYLOAD_INPUTS) | {
            f"{robot_name(i + 1)}.{f}" for i in range(n) for f in MOTION}:
        raise NativeBuildError(f"Mpc: the measured state does not match the prediction model's layout ({at.size})")
    indices = controller.layout_indices()
    q = controller.qp_constants
    constants = {
        "N_ROBOTS": n, "N_KEPT": controller.n_kept, "N_D": controller.n_d, "N_FULL": at.size,
        "SPLIT": controller.split, "MAX_HORIZON": MPC_MAX_HORIZON,
        "MEMORY_DOUBLES": mpc_memory_doubles(controller, MPC_MAX_HORIZON),
        "KEPT_INDICES": tuple(int(k) for k in indices.kept), "FULL_POSITION_INDICES": tuple(map(int, indices.full_position)),
        "FULL_VELOCITY_INDICES": tuple(map(int, indices.full_velocity)), "SPEED_INDICES": tuple(q.speed_index),
        "POSITION_INDICES": tuple(q.position_index), "VELOCITY_START": indices.velocity_start,
        "VELOCITY_COUNT": indices.velocity_count, "BALLOON_VELOCITY_START": indices.balloon_velocity_start,
        "YAW_INDEX": indices.yaw_index, "YAW_RATE_INDEX": indices.yaw_rate_index,
        "ROBOT_NAME_FORMAT": ROBOT_PREFIX + "%d", "LENGTH_BAND": LENGTH_BAND, "SLACK_MARGIN": SLACK_MARGIN,
        "SLACK_GROUND_SHARE": SLACK_GROUND_SHARE, "REST_RATE": REST_RATE, "RUNAWAY": RUNAWAY, "MIN_RADIUS": MIN_RADIUS,
        "DISTURBANCE_RCOND": RCOND, "STEP_TOLERANCE": STEP_TOLERANCE, "STEEP_TETHER_DEG": math.degrees(STEEP_TETHER),
        **{f"COSIM_STATUS_{status.name}": status.value for status in ControllerStatus},
        **choice_constants("KIND", tuple(CONTROLLERS)), **choice_constants("TIMING", COMPUTE_TIMES),
        **choice_constants("STALL", STALL_RESPONSES), **choice_constants("SOLVER", QP_SOLVERS),
    }
    commands = tuple(f"{robot_name(i + 1)}.{c}" for i in range(n) for c in COMMAND)
    library = (*MPC_SOURCES, *MPC_HEADERS)
    return NativeModel(
        identifier="Mpc",
        description="Payload controller computing the accelerations of the UGVs (controller.kind selects the law; "
                    "native: the MPC's C and generated model functions)",
        variables=tuple(controller_variables(robots)),
        functions=(*controller.model_functions(), geometry_function(model)),
        c_file="mpc.c",
        state_size=constants["MEMORY_DOUBLES"] + 2 * len(commands) + 2 * controller.n_d + 24,
        constants=constants,
        vectors={"P": tuple(shared_values(model).keys()), "X": tuple(full_state),
                 "PAYLOAD": ("payload.x", "payload.y", "payload.z"),
                 "PAYLOAD_VELOCITY": ("payload.vx", "payload.vy", "payload.vz"), "WIND": WIND_NAMES,
                 "CMD": commands, "EST": tuple(f"estimate.{name}" for name in DISTURBANCE_FIELDS),
                 "REF": ("ref.x", "ref.y", "ref.z")},
        library_sources=library,
        generated_sources={"mpc_library.c": mpc_library_unit()},
        included_only=tuple(path.name for path in MPC_SOURCES),
        build_parameters={"robots": robots},
    )


def choice_constants(prefix: str, names: tuple[str, ...]) -> dict[str, object]:
    """A string parameter's allowed values for the C: PREFIX_CHOICES (the names, in order), PREFIX_COUNT, and
    PREFIX_NAME, each name's index (so the C branches on the Python list, written once)."""
    return {f"{prefix}_CHOICES": tuple(names), f"{prefix}_COUNT": len(names),
            **{f"{prefix}_{c_identifier(name).upper()}": k for k, name in enumerate(names)}}


def mpc_memory_doubles(controller, horizon: int) -> int:
    """The C controller's memory block [doubles] for ``horizon`` (csrc/mpc_controller.h, cosim_mpc_memory_size)."""
    import ctypes

    from cosim.mpc.core import CMpc

    config = CMpc()
    config.stage.N, config.stage.nx, config.stage.nt = horizon, controller.n_x, controller.n
    config.stage.split, config.n_d = controller.split, controller.n_d
    library = controller.numerics.c
    library.cosim_mpc_memory_size.restype = ctypes.c_size_t
    return int(library.cosim_mpc_memory_size(ctypes.byref(config)))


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
                                                       "UgvSerialBridge": bridge_native, "Mpc": mpc_native}
