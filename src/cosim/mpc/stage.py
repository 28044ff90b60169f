"""The MPC's QP stage (csrc/mpc_stage.h) as ctypes structures, for the C sample (cosim.mpc.core).

``StageSolver`` holds what does not change from sample to sample (sizes, weights, the model's linearisation
and shooting as functions in CasADi's calling convention, the SQP's settings). A model function is the
compiled library's symbol when the model code is compiled (cosim.mpc.codegen), else a ctypes callback into
CasADi's interpreter (``casadi_function``).
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import casadi as ca
import numpy as np


_DOUBLES = ctypes.POINTER(ctypes.c_double)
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


def _pointer(array: np.ndarray | None, kind=_DOUBLES):
    return None if array is None else array.ctypes.data_as(kind)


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

    _fields_ = [("shoot", CFunction), ("substeps", ctypes.c_int), ("max_iterations", ctypes.c_int),
                ("defect_tolerance", ctypes.c_double), ("step_damping", ctypes.c_double)]


class StageSolver:
    """The constant part of every sample's QP of one controller (CosimStageModel) and the SQP's settings
    (CosimSqpSettings), with the arrays and functions they point to kept alive."""

    def __init__(self, sizes: dict, linear: tuple[CFunction, object], arrays: dict, shoot: tuple[CFunction, object],
                 sqp: dict):
        self._keep = {name: np.ascontiguousarray(value) for name, value in arrays.items()}
        self._owners = (linear[1], shoot[1])
        k = self._keep
        self.model = CStageModel(sizes["N"], sizes["nx"], sizes["nt"], sizes["ny"], sizes["split"],
                                 sizes["sample_time"], sizes["latency"], _pointer(k["params"]), linear[0],
                                 _pointer(k["compliance"]), sizes["tether_length"], sizes["tether_stiffness"],
                                 sizes["length_band"], _pointer(k["output_weights"]), _pointer(k["tension_weights"]),
                                 _pointer(k["accel_hessian"]), _pointer(k["accel_gradient_map"]), sizes["a_max"],
                                 _pointer(k["speed_index"], _INTS), _pointer(k["position_index"], _INTS))
        self.sqp_settings = CSqpSettings(shoot[0], sqp["substeps"], sqp["max_iterations"], sqp["defect_tolerance"],
                                         sqp["step_damping"])
