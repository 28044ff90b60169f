"""One MPC sample in C (csrc/mpc_controller.c), from Python through ctypes.

``MpcCore`` holds the controller's constant part (``CMpc``: the stage, the SQP settings, the state layout, the
settings), its memory (one block of doubles, everything a later sample depends on) and its workspace.
``MpcCore.sample`` runs a whole sample; the other methods run one part of it alone, as the sample does (for
tests and tools). cosim.mpc.controller.MpcController builds one; its module docstring states the method.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass

import numpy as np

from ..controller_status import ControllerStatus
from .numerics import BAD_SIZE, SINGULAR, MpcNumerics
from .stage import CSqpSettings, CStageModel, StageSolver

_DOUBLES = ctypes.POINTER(ctypes.c_double)
_INTS = ctypes.POINTER(ctypes.c_int)
#: COSIM_MESSAGE_SIZE (csrc/mpc_controller.h).
MESSAGE_SIZE = 512


class CMpcSettings(ctypes.Structure):
    """CosimMpcSettings (csrc/mpc_controller.h)."""

    _fields_ = [(name, ctypes.c_double) for name in ("disturbance_gain", "disturbance_speed", "disturbance_rcond",
                                                     "liftoff_speed", "ground_clearance", "min_tension", "stall_speed")]
    _fields_ += [("stall_hold", ctypes.c_int)]
    _fields_ += [(name, ctypes.c_double) for name in (
        "max_speed", "max_ugv_position", "max_payload_horizontal", "payload_min_z", "payload_max_z", "slack_limit_sq",
        "slack_ground_force", "rest_rate", "runaway", "min_radius", "time_budget", "weight_formation", "weight_heading",
        "weight_heading_rate", "weight_speed")]


class CMpc(ctypes.Structure):
    """CosimMpc (csrc/mpc_controller.h)."""

    _fields_ = [("stage", CStageModel), ("sqp", CSqpSettings), ("nmpc", ctypes.c_int), ("n_full", ctypes.c_int),
                ("n_kept", ctypes.c_int), ("n_d", ctypes.c_int), ("kept", _INTS), ("velocity_start", ctypes.c_int),
                ("velocity_count", ctypes.c_int), ("balloon_velocity_start", ctypes.c_int),
                ("yaw_index", ctypes.c_int), ("yaw_rate_index", ctypes.c_int), ("full_position", _INTS),
                ("full_velocity", _INTS), ("robot_name_format", ctypes.c_char_p), ("settings", CMpcSettings)]


#: The parts of the memory block, in order (CosimMpcMemory).
MEMORY_FIELDS = ("have_plan", "plan_u", "plan_x", "committed", "have_tensions", "previous_tensions", "first_scaled",
                 "first_scale", "scaled", "scale", "have_formation", "offsets", "heading", "estimate", "have_expected",
                 "expected", "have_bridge", "bridge_inputs", "expected_wind", "sensitivity", "have_velocities",
                 "planned_velocities", "stopped", "have_hold", "hold_point", "output_offset")


class CMpcMemory(ctypes.Structure):
    """CosimMpcMemory (csrc/mpc_controller.h)."""

    _fields_ = [(name, _DOUBLES) for name in MEMORY_FIELDS]


class CMpcMeasurement(ctypes.Structure):
    """CosimMpcMeasurement (csrc/mpc_controller.h)."""

    _fields_ = [("state", _DOUBLES), ("references", _DOUBLES), ("wind", _DOUBLES), ("payload_position", _DOUBLES),
                ("ground_force", ctypes.c_double)]


class CMpcResult(ctypes.Structure):
    """CosimMpcResult (csrc/mpc_controller.h)."""

    _fields_ = [("accelerations", _DOUBLES), ("status", ctypes.c_int), ("iterations", ctypes.c_int),
                ("out_of_time", ctypes.c_int), ("heap_allocations", ctypes.c_int),
                ("message", ctypes.c_char * MESSAGE_SIZE)]


@dataclass(frozen=True)
class StateLayoutIndices:
    """Where the C finds the quantities it reads in the full state (cosim.mpc.prediction.StateLayout)."""

    n_full: int
    kept: np.ndarray  # the full-state index of each optimised state
    velocity_start: int
    velocity_count: int
    balloon_velocity_start: int
    yaw_index: int
    yaw_rate_index: int
    full_position: np.ndarray  # x, y of every robot
    full_velocity: np.ndarray  # vx, vy of every robot


@dataclass
class SampleOutcome:
    """What one sample returned: accelerations (n, 3) [m/s^2, rad/s^2], status, iterations, message, whether the
    time budget ended the solve, and the QP solver's allocations that did not fit its arena (0 expected)."""

    accelerations: np.ndarray
    status: ControllerStatus
    iterations: int
    message: str
    out_of_time: bool = False
    heap_allocations: int = 0


def _pointer(array: np.ndarray | None, kind=_DOUBLES):
    return None if array is None else array.ctypes.data_as(kind)


def _doubles(array) -> np.ndarray:
    return np.ascontiguousarray(array, dtype=float)


def _check(status: int, what: str) -> None:
    """A C status as the Python error it stands for."""
    if status == SINGULAR:
        raise np.linalg.LinAlgError(f"{what}: a linear system is singular or not finite")
    if status == BAD_SIZE:
        raise ValueError(f"{what}: sizes out of range")
    if status:
        raise ValueError(f"{what}: a model function failed (C status {status})")


class MpcCore:
    """The C controller of one MpcController (module docstring)."""

    def __init__(self, numerics: MpcNumerics, stage: StageSolver, nmpc: bool, layout: StateLayoutIndices,
                 n_d: int, settings: CMpcSettings, robot_name_format: str):
        self._stage = stage  # keeps the stage model's arrays and functions alive
        self._keep = {"kept": np.ascontiguousarray(layout.kept, dtype=np.intc),
                      "full_position": np.ascontiguousarray(layout.full_position, dtype=np.intc),
                      "full_velocity": np.ascontiguousarray(layout.full_velocity, dtype=np.intc),
                      "name": robot_name_format.encode()}
        k = self._keep
        self.config = CMpc(stage.model, stage.sqp_settings, int(nmpc), layout.n_full, len(layout.kept), n_d,
                           _pointer(k["kept"], _INTS), layout.velocity_start, layout.velocity_count,
                           layout.balloon_velocity_start, layout.yaw_index, layout.yaw_rate_index,
                           _pointer(k["full_position"], _INTS), _pointer(k["full_velocity"], _INTS), k["name"], settings)
        self.c = numerics.c
        self._declare()
        config = ctypes.byref(self.config)
        self.memory = np.zeros(self.c.cosim_mpc_memory_size(config))
        self.work = np.empty(self.c.cosim_mpc_work_size(config))
        self._views = self._memory_views()

    def _declare(self) -> None:
        c, config = self.c, ctypes.POINTER(CMpc)
        for name in ("cosim_mpc_memory_size", "cosim_mpc_work_size"):
            getattr(c, name).restype = ctypes.c_size_t
            getattr(c, name).argtypes = [config]
        c.cosim_mpc_memory_bind.restype = None
        c.cosim_mpc_memory_bind.argtypes = [config, _DOUBLES, ctypes.POINTER(CMpcMemory)]
        c.cosim_mpc_sample.argtypes = [config, _DOUBLES, ctypes.POINTER(CMpcMeasurement), ctypes.POINTER(CMpcResult),
                                       _DOUBLES]
        c.cosim_mpc_static_balance.argtypes = [config, *[_DOUBLES] * 5]
        c.cosim_mpc_hold_formation.restype = None
        c.cosim_mpc_hold_formation.argtypes = [config, _DOUBLES, _DOUBLES]
        c.cosim_mpc_max_state_rows.argtypes = [config]
        c.cosim_mpc_state_cost.argtypes = [config, _DOUBLES, _DOUBLES, _DOUBLES]
        c.cosim_mpc_check_stalls.restype = None
        c.cosim_mpc_check_stalls.argtypes = [config, _DOUBLES, _DOUBLES, _DOUBLES]
        c.cosim_mpc_nominal.argtypes = [config, *[_DOUBLES] * 7]
        c.cosim_mpc_plan.argtypes = [config, *[_DOUBLES] * 10, _INTS, _INTS, ctypes.POINTER(CMpcResult), _DOUBLES]

    def _memory_views(self) -> dict[str, np.ndarray]:
        """Each part of the memory block as a view into it (MEMORY_FIELDS)."""
        bound = CMpcMemory()
        self.c.cosim_mpc_memory_bind(ctypes.byref(self.config), _pointer(self.memory), ctypes.byref(bound))
        base = self.memory.ctypes.data
        starts = [(ctypes.cast(getattr(bound, name), ctypes.c_void_p).value - base) // 8 for name in MEMORY_FIELDS]
        ends = [*starts[1:], len(self.memory)]
        return {name: self.memory[start:end] for name, start, end in zip(MEMORY_FIELDS, starts, ends)}

    def view(self, name: str) -> np.ndarray:
        """A part of the memory (MEMORY_FIELDS), as a view (writing it changes the controller)."""
        return self._views[name]

    def flag(self, name: str) -> bool:
        """A have_* part of the memory."""
        return bool(self._views[name][0] != 0.0)

    # -- a sample, and its parts ---------------------------------------------------------------------------------
    def sample(self, state, references, wind, payload_position, ground_force: float) -> SampleOutcome:
        """One sample (csrc/mpc_controller.h, cosim_mpc_sample): the full state, the references (N, 3) [m], the
        wind [m/s], the measured payload [m] (None: not measured), the ground's force on it [N]."""
        state, references, wind = _doubles(state), _doubles(references), _doubles(wind)
        payload = None if payload_position is None else _doubles(payload_position)
        accelerations = np.zeros((self.config.stage.nt, 3))
        measurement = CMpcMeasurement(_pointer(state), _pointer(references), _pointer(wind), _pointer(payload),
                                      float(ground_force))
        result = CMpcResult(_pointer(accelerations))
        _check(self.c.cosim_mpc_sample(ctypes.byref(self.config), _pointer(self.memory), ctypes.byref(measurement),
                                       ctypes.byref(result), _pointer(self.work)), "the MPC sample")
        return SampleOutcome(accelerations, ControllerStatus(result.status), int(result.iterations),
                             result.message.decode(errors="replace"), bool(result.out_of_time),
                             int(result.heap_allocations))

    def static_balance(self, state, wind) -> tuple[np.ndarray, np.ndarray]:
        """(tensions [N], disturbances) holding the balloon and payload still in the full state."""
        tensions, disturbance = np.empty(self.config.stage.nt), np.empty(self.config.n_d)
        _check(self.c.cosim_mpc_static_balance(ctypes.byref(self.config), _pointer(_doubles(state)),
                                               _pointer(_doubles(wind)), _pointer(tensions), _pointer(disturbance),
                                               _pointer(self.work)), "the static balance")
        return tensions, disturbance

    def hold_formation(self, state) -> None:
        """Hold the formation and yaw of the full state from now on."""
        self.c.cosim_mpc_hold_formation(ctypes.byref(self.config), _pointer(self.memory), _pointer(_doubles(state)))

    def state_cost(self) -> tuple[np.ndarray, np.ndarray]:
        """The state cost's weighted rows (ns, nx) and targets (ns)."""
        config = ctypes.byref(self.config)
        most = self.c.cosim_mpc_max_state_rows(config)
        rows, targets = np.zeros((most, self.config.stage.nx)), np.zeros(most)
        count = self.c.cosim_mpc_state_cost(config, _pointer(self.memory), _pointer(rows), _pointer(targets))
        return rows[:count].copy(), targets[:count].copy()

    def check_stalls(self, state, payload) -> None:
        """The stall monitor's check of the full state against the planned velocities (memory)."""
        self.c.cosim_mpc_check_stalls(ctypes.byref(self.config), _pointer(self.memory), _pointer(_doubles(state)),
                                      _pointer(_doubles(payload)))

    def nominal(self, z0, t_prev, wind) -> tuple[np.ndarray, np.ndarray]:
        """(u (N, nu), x (N, nx)): the nominal trajectory from the optimised state z0."""
        m = self.config.stage
        u, x = np.empty((m.N, 3 * m.nt)), np.empty((m.N, m.nx))
        _check(self.c.cosim_mpc_nominal(ctypes.byref(self.config), _pointer(self.memory), _pointer(_doubles(z0)),
                                        _pointer(_doubles(t_prev)), _pointer(_doubles(wind)), _pointer(u), _pointer(x),
                                        _pointer(self.work)), "the nominal trajectory")
        return u, x

    def plan(self, z0, t_prev, refs, wind, u_nom, x_nom) -> tuple[np.ndarray | None, np.ndarray | None, str, np.ndarray]:
        """(u, x, message, lengths_sq) of the sample's QP or SQP from u_nom, x_nom (cosim_mpc_plan); u, x None
        without a plan."""
        m = self.config.stage
        u, x, lengths = np.empty((m.N, 3 * m.nt)), np.empty((m.N, m.nx)), np.empty(m.nt)
        solved, softened, result = ctypes.c_int(0), ctypes.c_int(0), CMpcResult()
        arrays = [_doubles(v) for v in (z0, t_prev, refs, wind, u_nom, x_nom)]
        _check(self.c.cosim_mpc_plan(ctypes.byref(self.config), _pointer(self.memory), *map(_pointer, arrays),
                                     _pointer(u), _pointer(x), _pointer(lengths), ctypes.byref(solved),
                                     ctypes.byref(softened), ctypes.byref(result), _pointer(self.work)), "the plan")
        message = result.message.decode(errors="replace")
        return (u, x, message, lengths) if solved.value else (None, None, message, lengths)
