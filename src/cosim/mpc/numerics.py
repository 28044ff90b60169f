"""The MPC's numerical building blocks as compiled C (csrc/mpc_numerics.c, csrc/mpc_qp.c), called through ctypes.

The C is the one implementation of the exact zero-order-hold discretisation (cosim.mpc.discretise states the
method), the tension elimination and the condensing (cosim.mpc.qp states the equations), and the QP solver,
DAQP compiled from its pinned C sources (csrc/daqp). The QP's assembly (its cost and rows) is called only from
the C stage (csrc/mpc_stage.c, cosim.mpc.stage); ``RowLimits`` is its limits' structure. It is compiled at
the build into Mpc.fmu's resources/compiled (``MPC_NUMERICS.compile_into``) and found there first; elsewhere
(the bench, the tests) into the compile cache (cosim.mpc.codegen.cache_dir) on first use. A singular linear
system raises numpy.linalg.LinAlgError, as numpy's solvers do.
"""

from __future__ import annotations

import ctypes
from functools import lru_cache
from pathlib import Path

import numpy as np

from ..clib import CSRC_FOLDER, PROJECT_FLAGS, ProjectLibrary
from ..controller_status import ControllerStatus
from ..errors import CosimError

#: DAQP's C sources, pinned (csrc/daqp/README.md records where they come from and their digest).
DAQP_FOLDER = CSRC_FOLDER / "daqp"
DAQP_VERSION = "0.11.0"


def status_defines() -> tuple[str, ...]:
    """-DCOSIM_STATUS_OK=0 ...: cosim.controller_status's codes, which the C sample reports (csrc/mpc_controller.h)."""
    return tuple(f"-DCOSIM_STATUS_{status.name}={status.value}" for status in ControllerStatus)


#: The C sources of the MPC, in the order they are compiled (one translation unit: the arena before DAQP,
#: mpc_arena.h), and their headers.
#: The project's C of the MPC (and the waypoint parser Mpc.fmu and cosim.reference share), then DAQP's.
MPC_UNITS = ("mpc_numerics", "mpc_qp", "mpc_stage", "mpc_controller", "baseline", "mpc_arena", "waypoints")
MPC_SOURCES = tuple(CSRC_FOLDER / f"{name}.c" for name in MPC_UNITS) + tuple(sorted(DAQP_FOLDER.glob("*.c")))
MPC_HEADERS = tuple(CSRC_FOLDER / f"{name}.h" for name in MPC_UNITS) + tuple(sorted(DAQP_FOLDER.glob("*.h")))
#: DAQP's time limit needs its timer (PROFILING), which needs POSIX's clock_gettime.
MPC_DEFINES = ("-DPROFILING", "-D_POSIX_C_SOURCE=200809L", *status_defines())
MPC_NUMERICS = ProjectLibrary("mpc_numerics", MPC_SOURCES, MPC_HEADERS, (*PROJECT_FLAGS, *MPC_DEFINES))
#: Return values of the C (mpc_numerics.h).
SINGULAR, BAD_SIZE = 1, 2

_WAYPOINT_PROBLEM = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p)
_DOUBLES = ctypes.POINTER(ctypes.c_double)
_INT = ctypes.c_int


def _pointer(array: np.ndarray | None):
    """A C pointer to a C-contiguous float64 (or uint8) array, or NULL."""
    if array is None:
        return None
    return array.ctypes.data_as(_DOUBLES if array.dtype == np.float64 else ctypes.POINTER(ctypes.c_ubyte))


def _doubles(array) -> np.ndarray:
    return np.ascontiguousarray(array, dtype=float)


def _unset(*shape: int) -> np.ndarray:
    """An output array for the C to fill, every entry NaN until it does: an entry the C leaves unset (as it may
    in the FMU, whose workspace carries the last sample's values) then shows in every result."""
    return np.full(shape, np.nan)


def _check(status: int, what: str) -> None:
    if status == SINGULAR:
        raise np.linalg.LinAlgError(f"{what}: a linear system is singular or not finite")
    if status != 0:
        raise CosimError(f"{what}: sizes out of range (C status {status})")


class RowLimits(ctypes.Structure):
    """CosimRowLimits (csrc/mpc_numerics.h): the limits of the QP's general rows [SI units]."""

    _fields_ = [("min_tension", ctypes.c_double), ("max_speed", ctypes.c_double),
                ("max_ugv_position", ctypes.c_double), ("payload_low", ctypes.c_double * 3),
                ("payload_high", ctypes.c_double * 3), ("slack_limit_sq", ctypes.c_double)]


class MpcNumerics:
    """The compiled building blocks (module docstring); each method states its shapes."""

    def __init__(self, library: ctypes.CDLL):
        self.c = library
        size = ctypes.c_size_t
        library.cosim_balanced_norm.restype = ctypes.c_double
        library.cosim_balanced_norm.argtypes = [_INT, _DOUBLES, _DOUBLES]
        for name, count in (("cosim_balancing_work_size", 1), ("cosim_expm_work_size", 2), ("cosim_zoh_work_size", 3),
                            ("cosim_eliminate_work_size", 3)):
            getattr(library, name).restype = size
            getattr(library, name).argtypes = [_INT] * count
        library.cosim_balancing.restype = None
        library.cosim_balancing.argtypes = [_INT, _DOUBLES, _DOUBLES, ctypes.c_double, ctypes.c_double, _INT, _DOUBLES,
                                            _DOUBLES]
        library.cosim_expm_top_row.argtypes = [_INT, _INT, _INT, _DOUBLES, size, _DOUBLES, _DOUBLES, ctypes.c_double,
                                               _DOUBLES, _DOUBLES, _DOUBLES]
        library.cosim_zoh.argtypes = [_INT, _INT, _INT, _DOUBLES, _INT, ctypes.c_double, _DOUBLES,
                                      ctypes.POINTER(_INT), _DOUBLES, _DOUBLES, _DOUBLES, _DOUBLES]
        library.cosim_eliminate_tensions.argtypes = [_INT, _INT, _INT, _INT, *[_DOUBLES] * 6,
                                                     ctypes.POINTER(ctypes.c_ubyte), *[_DOUBLES] * 7]
        library.cosim_condense.restype = None
        library.cosim_condense.argtypes = [_INT, _INT, _INT, *[_DOUBLES] * 6]
        library.cosim_mpc_qp_constants.restype = None
        library.cosim_mpc_qp_constants.argtypes = [_INT, _INT, ctypes.c_void_p, *[_DOUBLES] * 4]
        library.cosim_baseline_command.restype = None
        library.cosim_baseline_command.argtypes = [ctypes.c_void_p, _INT, *[_DOUBLES] * 6]
        library.cosim_mpc_compliance.restype = None
        library.cosim_mpc_compliance.argtypes = [_INT, ctypes.c_double, ctypes.c_double, _DOUBLES]
        library.cosim_lstsq_work_size.restype = size
        library.cosim_lstsq_work_size.argtypes = [_INT, _INT]
        for name in ("cosim_lstsq", "cosim_untaken_projector"):
            getattr(library, name).restype = None
        library.cosim_lstsq.argtypes = [_INT, _INT, _DOUBLES, _DOUBLES, ctypes.c_double, _DOUBLES, _DOUBLES]
        library.cosim_untaken_projector.argtypes = [_INT, _INT, _DOUBLES, ctypes.c_double, _DOUBLES, _DOUBLES]
        library.cosim_waypoint_capacity.argtypes = [ctypes.c_char_p]
        library.cosim_parse_waypoints.argtypes = [ctypes.c_char_p, ctypes.c_char_p, _DOUBLES, _DOUBLES, _INT,
                                                  ctypes.POINTER(_INT), _WAYPOINT_PROBLEM, ctypes.c_void_p]
        library.cosim_waypoint_index.argtypes = [_DOUBLES, _INT, ctypes.c_double]
        library.cosim_qp_solve.argtypes = [_INT, _INT, *[_DOUBLES] * 5, ctypes.POINTER(_INT), _INT, ctypes.c_double,
                                           ctypes.c_void_p, _DOUBLES, ctypes.POINTER(_INT)]

    def balanced_norm(self, envelope: np.ndarray, scale: np.ndarray) -> float:
        """The 1-norm of D^-1 |A| D, D = diag(scale), A (n, n)."""
        envelope, scale = _doubles(envelope), _doubles(scale)
        return float(self.c.cosim_balanced_norm(len(scale), _pointer(envelope), _pointer(scale)))

    def balancing(self, envelope: np.ndarray, start: np.ndarray | None = None, floor: float = 1e-3,
                  tolerance: float = 0.1, max_iterations: int = 10000) -> np.ndarray:
        """D (n,) bringing the column sums of D^-1 (|A| + floor max|A|) D within ``tolerance`` of each other
        (power iteration on the left Perron vector from ``start``, default ones)."""
        envelope = _doubles(envelope)
        n = envelope.shape[0]
        start = None if start is None else _doubles(start)
        scale, work = np.empty(n), np.empty(self.c.cosim_balancing_work_size(n))
        self.c.cosim_balancing(n, _pointer(envelope), _pointer(start), floor, tolerance, max_iterations,
                               _pointer(scale), _pointer(work))
        return scale

    def expm_top_row(self, top: np.ndarray, z: np.ndarray, state_scale: np.ndarray,
                     dt: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
        """([E, F] (K, n, n + m), G (m, m)) with expm(dt [[X, Y], [0, Z]]) = [[E, F], [0, G]], top = [X, Y]."""
        top, z, state_scale = _doubles(top), _doubles(z), _doubles(state_scale)
        k, n, width = top.shape
        m = width - n
        result, result_z = _unset(*top.shape), _unset(m, m)
        work = _unset(self.c.cosim_expm_work_size(n, m))
        _check(self.c.cosim_expm_top_row(k, n, m, _pointer(top), n * width, _pointer(z), _pointer(state_scale), dt,
                                         _pointer(result), _pointer(result_z), _pointer(work)), "expm_top_row")
        return result, result_z

    def zoh(self, models: np.ndarray, split: int, dt: float,
            state_scale: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(A_d, B_d, d, balancing) of the models [A_k, B_k, c_k] (K, n, n + m + 1) held over dt [s]
        (cosim.mpc.discretise.ZeroOrderHold), from the previous ``state_scale`` (None: none yet)."""
        models = _doubles(models)
        k, n, width = models.shape
        m = width - n - 1
        scale = np.ones(n)
        scaled = _INT(0)
        if state_scale is not None and len(state_scale) <= n:
            scale[:len(state_scale)] = state_scale
            scaled.value = len(state_scale)
        a_d, b_d, d = _unset(k, n, n), _unset(k, n, m), _unset(k, n)
        work = _unset(self.c.cosim_zoh_work_size(k, n, m))
        _check(self.c.cosim_zoh(k, n, m, _pointer(models), split, dt, _pointer(scale), ctypes.byref(scaled),
                                _pointer(a_d), _pointer(b_d), _pointer(d), _pointer(work)), "zero-order hold")
        return a_d, b_d, d, scale[:scaled.value].copy()

    def eliminate_tensions(self, a_d, b_d, d, taut_rows, taut_rhs, n_tensions: int, compliance=None, slack=None):
        """(F, J, t, A~, B~, d~) of cosim.mpc.qp.eliminate_tensions."""
        a_d, b_d, d, taut_rows, taut_rhs = (_doubles(v) for v in (a_d, b_d, d, taut_rows, taut_rhs))
        stages, nx, nb = b_d.shape
        na = nb - n_tensions
        compliance = None if compliance is None else _doubles(compliance)
        slack = None if slack is None or not np.any(slack) else np.ascontiguousarray(slack, dtype=np.uint8)
        out = (_unset(stages, n_tensions, nx), _unset(stages, n_tensions, na), _unset(stages, n_tensions),
               _unset(stages, nx, nx), _unset(stages, nx, na), _unset(stages, nx))
        work = _unset(self.c.cosim_eliminate_work_size(nx, n_tensions, na))
        _check(self.c.cosim_eliminate_tensions(stages, nx, n_tensions, na, *map(_pointer, (a_d, b_d, d, taut_rows,
                                                                                       taut_rhs, compliance)),
                                               _pointer(slack), *map(_pointer, out), _pointer(work)),
               "the taut tethers' tensions")
        return out

    def condense(self, a, b, d, x0) -> tuple[np.ndarray, np.ndarray]:
        """G (N + 1, nx, N nu) and c (N + 1, nx) of cosim.mpc.qp.condense."""
        a, b, d, x0 = (_doubles(v) for v in (a, b, d, x0))
        stages, nx, nu = b.shape
        g, c = _unset(stages + 1, nx, stages * nu), _unset(stages + 1, nx)
        self.c.cosim_condense(stages, nx, nu, *map(_pointer, (a, b, d, x0, g, c)))
        return g, c


    def lstsq(self, a: np.ndarray, b: np.ndarray, rcond: float) -> np.ndarray:
        """x (n) minimising |A x - b|, of least norm, A (m, n), singular values below rcond times the largest
        left out (csrc/mpc_controller.h, one-sided Jacobi; the disturbance observer's and the static balance's)."""
        a, b = _doubles(a), _doubles(b)
        m, n = a.shape
        x, work = np.empty(n), np.empty(self.c.cosim_lstsq_work_size(m, n))
        self.c.cosim_lstsq(m, n, _pointer(a), _pointer(b), rcond, _pointer(x), _pointer(work))
        return x

    def untaken_projector(self, a: np.ndarray, rcond: float) -> np.ndarray:
        """P = I - A A^+ (m, m), A (m, n): the projector onto what A's columns cannot reach."""
        a = _doubles(a)
        m, n = a.shape
        p, work = np.empty((m, m)), np.empty(self.c.cosim_lstsq_work_size(m, n))
        self.c.cosim_untaken_projector(m, n, _pointer(a), rcond, _pointer(p), _pointer(work))
        return p

    def parse_waypoints(self, text: str, name: str) -> tuple[np.ndarray, np.ndarray, list[str]]:
        """(times (rows,) [s], positions (rows, 3) [m], problems: one line each) of the text form (csrc/waypoints.c)."""
        encoded = text.encode("utf-8")
        capacity = self.c.cosim_waypoint_capacity(encoded)
        times, positions, rows, problems = np.zeros(capacity), np.zeros((capacity, 3)), _INT(0), []
        told = _WAYPOINT_PROBLEM(lambda _context, message: problems.append(message.decode("utf-8", "replace")))
        self.c.cosim_parse_waypoints(encoded, name.encode("utf-8"), _pointer(times), _pointer(positions), capacity,
                                     ctypes.byref(rows), told, None)
        return times[:rows.value].copy(), positions[:rows.value].copy(), problems

    def waypoint_index(self, times: np.ndarray, t: float) -> int:
        """The row that holds at ``t`` [s]: the last at or before it, the first before the first (csrc/waypoints.c)."""
        times = _doubles(times)
        return int(self.c.cosim_waypoint_index(_pointer(times), len(times), float(t)))

    def baseline_command(self, gains: tuple[float, ...], reference, payload, payload_velocity, positions,
                         velocities) -> np.ndarray:
        """(n, 3) [m/s^2, rad/s^2]: the baseline PD law (csrc/baseline.h) for ``gains`` (kp, kd, kz, kdz, kv,
        a_max) and robots at ``positions``, ``velocities`` (n, 2)."""
        positions, velocities = _doubles(positions), _doubles(velocities)
        out = np.empty((len(positions), 3))
        self.c.cosim_baseline_command(ctypes.byref((ctypes.c_double * 6)(*gains)), len(positions),
                                      *map(_pointer, map(_doubles, (reference, payload, payload_velocity))),
                                      _pointer(positions), _pointer(velocities), _pointer(out))
        return out

    def qp_constants(self, horizon: int, robots: int, weights: tuple[float, float, float, float]):
        """(W_y (5), W_T (n), the acceleration-change Hessian (nf, nf), its gradient map (nf, 2 n)) for
        ``weights`` = weight / scale of the position, swing rate, tension change, acceleration change."""
        nf, na = (horizon - 1) * 2 * robots, 2 * robots
        out = (np.empty(5), np.empty(robots), np.empty((nf, nf)), np.empty((nf, na)))
        self.c.cosim_mpc_qp_constants(horizon, robots, ctypes.byref((ctypes.c_double * 4)(*weights)),
                                      *map(_pointer, out))
        return out

    def compliance(self, robots: int, length: float, stiffness: float) -> np.ndarray:
        """e_i [m^2/N]: how much tether i's squared length K_i grows per newton of its tension in the taut rows.

        Three tethers (the paper): 0, rigid tethers K_i = L^2 (eq. 7); statics fixes their tensions. More:
        self-stress patterns (on a ring of four, (+, -, +, -)) pull on the balloon with no net force or
        torque, so rigid tethers leave them undetermined (the taut rows are singular); the tethers' own
        elasticity decides how they share the load, K_i = (L + T_i / k)^2 ~ L^2 + (2 L / k) T_i, with
        k = ``stiffness``, the plant's elastic tethers' (N/m), and L = ``length`` [m].
        """
        out = np.empty(robots)
        self.c.cosim_mpc_compliance(robots, length, stiffness, _pointer(out))
        return out

    def qp_solve(self, hessian, gradient, rows, upper, lower, sense, iteration_limit: int = 0,
                 time_limit: float = 0.0) -> tuple[np.ndarray, int, int]:
        """(w, DAQP's exit flag, iterations) of min 0.5 w'Hw + f'w s.t. lower <= [w; rows w] <= upper
        (csrc/mpc_qp.h: sense per constraint, 0 inequality, 5 equality, 8 soft; ``time_limit`` [s], 0 none)."""
        hessian, gradient, upper, lower = (_doubles(v).copy() for v in (hessian, gradient, upper, lower))
        n = len(gradient)
        rows = _doubles(rows).reshape(-1, n) if n else np.zeros((0, 0))
        sense = np.ascontiguousarray(sense, dtype=np.intc).copy()
        w, iterations = np.zeros(n), _INT(0)
        flag = self.c.cosim_qp_solve(n, rows.shape[0], _pointer(hessian), _pointer(gradient), _pointer(rows),
                                     _pointer(upper), _pointer(lower), sense.ctypes.data_as(ctypes.POINTER(_INT)),
                                     iteration_limit, time_limit, None, _pointer(w), ctypes.byref(iterations))
        return w, int(flag), int(iterations.value)


@lru_cache(maxsize=8)
def mpc_numerics(prebuilt: tuple[Path, ...] = ()) -> MpcNumerics:
    """The compiled building blocks, from the first ``prebuilt`` folder that has them, else the compile cache."""
    from .codegen import cache_dir

    library, reason = MPC_NUMERICS.find(prebuilt, cache_dir())
    if reason:
        raise CosimError(f"the MPC's numerics ({CSRC_FOLDER}) could not be compiled: {reason}")
    return MpcNumerics(ctypes.CDLL(str(library)))
