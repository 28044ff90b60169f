"""One QP of the MPC built and solved in C (csrc/mpc_stage.c), from Python through ctypes.

``StageSolver`` holds what does not change from sample to sample (sizes, weights, the model's linearisation
as a function in CasADi's calling convention, the workspace); ``StageSolver.solve`` runs one QP of
cosim.mpc.controller.QpStage. The linearisation is the compiled library's symbol when the model code is
compiled (cosim.mpc.codegen), else a ctypes callback into CasADi's interpreter.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from .numerics import MpcNumerics, RowLimits

_DOUBLES = ctypes.POINTER(ctypes.c_double)
_BYTES = ctypes.POINTER(ctypes.c_ubyte)
_INTS = ctypes.POINTER(ctypes.c_int)
EVAL = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.POINTER(_DOUBLES), ctypes.POINTER(_DOUBLES),
                        ctypes.POINTER(ctypes.c_longlong), _DOUBLES, ctypes.c_int)


class CFunction(ctypes.Structure):
    """CosimFunction (csrc/mpc_stage.h)."""

    _fields_ = [("eval", ctypes.c_void_p), ("n_arg", ctypes.c_int), ("n_res", ctypes.c_int), ("n_iw", ctypes.c_int),
                ("n_w", ctypes.c_int)]


class CStageModel(ctypes.Structure):
    """CosimStageModel (csrc/mpc_stage.h)."""

    _fields_ = [("N", ctypes.c_int), ("nx", ctypes.c_int), ("nt", ctypes.c_int), ("ny", ctypes.c_int),
                ("split", ctypes.c_int), ("sample_time", ctypes.c_double), ("latency", ctypes.c_double),
                ("params", _DOUBLES), ("linear", CFunction), ("compliance", _DOUBLES),
                ("tether_length", ctypes.c_double), ("tether_stiffness", ctypes.c_double),
                ("length_band", ctypes.c_double), ("output_weights", _DOUBLES), ("tension_weights", _DOUBLES),
                ("accel_hessian", _DOUBLES), ("accel_gradient_map", _DOUBLES), ("a_max", ctypes.c_double),
                ("speed_index", _INTS), ("position_index", _INTS)]


class CStageInput(ctypes.Structure):
    """CosimStageInput (csrc/mpc_stage.h)."""

    _fields_ = [("x0", _DOUBLES), ("u_nom", _DOUBLES), ("x_nom", _DOUBLES), ("shooting", _DOUBLES),
                ("wind", _DOUBLES), ("refs", _DOUBLES), ("t_prev", _DOUBLES), ("committed", _DOUBLES),
                ("stopped", _BYTES), ("state_rows", _DOUBLES), ("state_targets", _DOUBLES), ("ns", ctypes.c_int),
                ("limits", RowLimits), ("damping", ctypes.c_double), ("lengths_sq", _DOUBLES),
                ("have_lengths", ctypes.c_int), ("plausible", ctypes.c_int), ("first_scale", _DOUBLES),
                ("scale", _DOUBLES), ("first_scaled", ctypes.c_int), ("scaled", ctypes.c_int)]


class CStageResult(ctypes.Structure):
    """CosimStageResult (csrc/mpc_stage.h)."""

    _fields_ = [("u", _DOUBLES), ("x", _DOUBLES), ("transitions", _DOUBLES), ("flag", ctypes.c_int),
                ("iterations", ctypes.c_int), ("all_rows", ctypes.c_int), ("all_flag", ctypes.c_int),
                ("all_iterations", ctypes.c_int), ("softened", ctypes.c_int), ("retry_flag", ctypes.c_int),
                ("retry_iterations", ctypes.c_int), ("solved", ctypes.c_int)]


def _pointer(array: np.ndarray | None, kind=_DOUBLES):
    return None if array is None else array.ctypes.data_as(kind)


def _doubles(array) -> np.ndarray:
    return np.ascontiguousarray(array, dtype=float)


def casadi_function(fn: ca.Function, library: Path | None) -> tuple[CFunction, object]:
    """``fn`` in CasADi's calling convention: the compiled ``library``'s symbol of its name, or (None) a
    callback into CasADi's interpreter; and what must be kept alive while it is used."""
    if library is not None:
        loaded = ctypes.CDLL(str(library))
        sizes = [ctypes.c_longlong() for _ in range(4)]
        work = getattr(loaded, f"{fn.name()}_work")
        work.argtypes = [ctypes.POINTER(ctypes.c_longlong)] * 4
        work(*(ctypes.byref(v) for v in sizes))
        address = ctypes.cast(getattr(loaded, fn.name()), ctypes.c_void_p).value
        return CFunction(address, *(int(v.value) for v in sizes)), loaded
    sizes_in = [fn.numel_in(i) for i in range(fn.n_in())]
    sizes_out = [fn.numel_out(i) for i in range(fn.n_out())]
    shapes_in = [fn.size_in(i) for i in range(fn.n_in())]

    def evaluate(arg, res, _iw, _w, _mem) -> int:
        try:
            inputs = [np.ctypeslib.as_array(arg[i], (n,)).reshape(shape, order="F") for i, (n, shape)
                      in enumerate(zip(sizes_in, shapes_in))]
            for i, value in enumerate(fn(*inputs) if fn.n_out() > 1 else [fn(*inputs)]):
                np.ctypeslib.as_array(res[i], (sizes_out[i],))[:] = np.asarray(value, dtype=float).ravel(order="F")
        except Exception:  # noqa: BLE001 - an exception must not cross into C: the stage then fails
            return 1
        return 0

    callback = EVAL(evaluate)
    return CFunction(ctypes.cast(callback, ctypes.c_void_p).value, fn.n_in(), fn.n_out(), 0, 0), callback


class CSqpSettings(ctypes.Structure):
    """CosimSqpSettings (csrc/mpc_stage.h)."""

    _fields_ = [("shoot", CFunction), ("max_iterations", ctypes.c_int), ("defect_tolerance", ctypes.c_double),
                ("step_damping", ctypes.c_double)]


class CSqpResult(ctypes.Structure):
    """CosimSqpResult (csrc/mpc_stage.h)."""

    _fields_ = [("iterations", ctypes.c_int), ("converged", ctypes.c_int), ("gap", ctypes.c_double)]


@dataclass
class StageOutcome:
    """What one stage solve returned (csrc/mpc_stage.h, CosimStageResult)."""

    u: np.ndarray | None  # (N, 3 nt), None without a plan
    x: np.ndarray | None  # (N, nx)
    transitions: np.ndarray  # (N, nx, nx)
    message: str
    softened: bool
    iterations: int = 1  # SQP iterations (nmpc)


class StageSolver:
    """The constant part of every QpStage of one controller, and its workspace."""

    def __init__(self, numerics: MpcNumerics, sizes: dict, linear: tuple[CFunction, object], arrays: dict,
                 shoot: tuple[CFunction, object] | None = None):
        self.numerics = numerics
        self._keep = {name: np.ascontiguousarray(value) for name, value in arrays.items()}
        self._owners = (linear[1], None if shoot is None else shoot[1])
        self.shoot = None if shoot is None else shoot[0]
        k = self._keep
        self.model = CStageModel(sizes["N"], sizes["nx"], sizes["nt"], sizes["ny"], sizes["split"],
                                 sizes["sample_time"], sizes["latency"], _pointer(k["params"]), linear[0],
                                 _pointer(k["compliance"]), sizes["tether_length"], sizes["tether_stiffness"],
                                 sizes["length_band"], _pointer(k["output_weights"]), _pointer(k["tension_weights"]),
                                 _pointer(k["accel_hessian"]), _pointer(k["accel_gradient_map"]), sizes["a_max"],
                                 _pointer(k["speed_index"], _INTS), _pointer(k["position_index"], _INTS))
        library = numerics.c
        library.cosim_stage_work_size.restype = ctypes.c_size_t
        library.cosim_stage_work_size.argtypes = [ctypes.POINTER(CStageModel), ctypes.c_int]
        library.cosim_stage_solve.argtypes = [ctypes.POINTER(CStageModel), ctypes.POINTER(CStageInput),
                                              ctypes.POINTER(CStageResult), _DOUBLES]
        library.cosim_sqp_work_size.restype = ctypes.c_size_t
        library.cosim_sqp_work_size.argtypes = [ctypes.POINTER(CStageModel), ctypes.POINTER(CSqpSettings), ctypes.c_int]
        library.cosim_sqp_solve.argtypes = [ctypes.POINTER(CStageModel), ctypes.POINTER(CSqpSettings),
                                            ctypes.POINTER(CStageInput), _DOUBLES, _DOUBLES,
                                            ctypes.POINTER(CStageResult), ctypes.POINTER(CSqpResult), _DOUBLES]
        self._work: np.ndarray | None = None

    def set_latency(self, latency: float) -> None:
        """The first interval's length [s] (MpcController.set_latency)."""
        self.model.latency = float(latency)

    def solve(self, data: dict, lengths: dict, holds: tuple, damping: float) -> StageOutcome:
        """One QP: ``data`` holds x0, u_nom, x_nom, shooting (or None), wind, refs, t_prev, committed, stopped,
        state_rows, state_targets and limits; ``lengths`` carries lengths_sq, have and plausible from call to
        call of a sample; ``holds`` the two ZeroOrderHold objects (first interval, the others), whose balancing
        is carried from sample to sample. Raises numpy.linalg.LinAlgError when a system is singular."""
        return self._run(data, lengths, holds, damping, None)

    def sqp(self, data: dict, lengths: dict, holds: tuple, settings: CSqpSettings) -> StageOutcome:
        """nmpc: QP steps from data's u_nom, x_nom (``solve``'s arguments; the shooting computed in C) until the
        gaps close or ``settings.max_iterations`` (csrc/mpc_stage.h, cosim_sqp_solve)."""
        return self._run(data, lengths, holds, 0.0, settings)

    def _run(self, data: dict, lengths: dict, holds: tuple, damping: float, sqp: CSqpSettings | None) -> StageOutcome:
        m = self.model
        N, nx, nt = m.N, m.nx, m.nt
        arrays = {name: None if data.get(name) is None else _doubles(data[name]) for name in
                  ("x0", "u_nom", "x_nom", "shooting", "wind", "refs", "t_prev", "committed", "state_rows",
                   "state_targets")}
        if sqp is not None:  # the SQP writes its iterates into these: the caller's arrays stay as they were
            arrays["u_nom"], arrays["x_nom"] = arrays["u_nom"].copy(), arrays["x_nom"].copy()
        stopped = np.ascontiguousarray(data["stopped"], dtype=np.uint8)
        ns = len(arrays["state_targets"])
        scales, scaled = [np.ones(nx), np.ones(nx)], [0, 0]
        for i, hold in enumerate(holds):
            if hold.state_scale is not None and len(hold.state_scale) <= nx:
                scales[i][:len(hold.state_scale)] = hold.state_scale
                scaled[i] = len(hold.state_scale)
        given = CStageInput(*(_pointer(arrays[name]) for name in ("x0", "u_nom", "x_nom", "shooting", "wind", "refs",
                                                                  "t_prev", "committed")),
                            _pointer(stopped, _BYTES), _pointer(arrays["state_rows"]), _pointer(arrays["state_targets"]),
                            ns, data["limits"], damping, _pointer(lengths["lengths_sq"]), int(lengths["have"]),
                            int(lengths["plausible"]), _pointer(scales[0]), _pointer(scales[1]), scaled[0], scaled[1])
        u, x, transitions = np.empty((N, 3 * nt)), np.empty((N, nx)), np.empty((N, nx, nx))
        result, progress = CStageResult(_pointer(u), _pointer(x), _pointer(transitions)), CSqpResult()
        library = self.numerics.c
        size = (library.cosim_stage_work_size(ctypes.byref(m), ns) if sqp is None
                else library.cosim_sqp_work_size(ctypes.byref(m), ctypes.byref(sqp), ns))
        if self._work is None or len(self._work) < size:
            self._work = np.empty(size)
        if sqp is None:
            status = library.cosim_stage_solve(ctypes.byref(m), ctypes.byref(given), ctypes.byref(result),
                                               _pointer(self._work))
        else:
            status = library.cosim_sqp_solve(ctypes.byref(m), ctypes.byref(sqp), ctypes.byref(given),
                                             _pointer(arrays["u_nom"]), _pointer(arrays["x_nom"]), ctypes.byref(result),
                                             ctypes.byref(progress), _pointer(self._work))
        for i, hold in enumerate(holds):
            count = (given.first_scaled, given.scaled)[i]
            hold.state_scale = scales[i][:count].copy() if count else hold.state_scale
        lengths["have"], lengths["plausible"] = bool(given.have_lengths), bool(given.plausible)
        if status == 1:
            raise np.linalg.LinAlgError("a linear system of the stage is singular or not finite")
        if status != 0:
            raise ValueError(f"the stage's model function or sizes failed (C status {status})")
        message = _message(result, N)
        if sqp is not None and result.solved:
            message = (f"{'converged' if progress.converged else 'stopped'}: gap {progress.gap:.1e} after "
                       f"{progress.iterations} SQP iterations")
            u, x = arrays["u_nom"], arrays["x_nom"]
        return StageOutcome(u if result.solved else None, x if result.solved else None, transitions, message,
                            bool(result.softened), progress.iterations if sqp is not None else 1)


def _message(result: CStageResult, horizon: int) -> str:
    """The solver's words, as the Python stage said them."""
    if horizon == 1:
        return "no free inputs"
    first = _daqp_words(result.flag, result.iterations)
    message = f"{_daqp_words(result.all_flag, result.all_iterations)} (all bounds)" if result.all_rows else first
    if result.softened:
        message += f"; {_daqp_words(result.retry_flag, result.retry_iterations)} with the tension bounds soft"
    return message


def _daqp_words(flag: int, iterations: int) -> str:
    return (f"daqp solved in {iterations} iterations" if flag in (1, 2)
            else f"daqp exit flag {flag} after {iterations} iterations")
