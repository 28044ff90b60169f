"""The rest-state search's root finder from Python: the C of csrc/rest_state.c, compiled once and called by ctypes.

BalloonPlant.fmu compiles the same file into its binary (fmus/native), so cosim.equilibrium and the
native plant find their rest states with one algorithm (Levenberg-Marquardt, written once in C). The
library is built on first use into the compile cache (cosim.mpc.codegen.cache_dir), named after the
SHA-256 of the source; building needs a C compiler (cosim.clib.c_compiler), as the FMUs' build does.
"""

from __future__ import annotations

import ctypes
import hashlib
from collections.abc import Callable
from functools import lru_cache
from pathlib import Path

import numpy as np

from .clib import build_shared_library
from .errors import CosimError

SOURCE_FOLDER = Path(__file__).resolve().parent / "csrc"
SOURCE = SOURCE_FOLDER / "rest_state.c"
FLAGS = ("-O2", "-shared", "-fPIC", "-std=c99")
#: The most unknowns the C search takes (REST_NZ_MAX of csrc/rest_state.h).
MAX_UNKNOWNS = 32

_DOUBLES = ctypes.POINTER(ctypes.c_double)
_RESIDUAL = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, _DOUBLES, _DOUBLES, _DOUBLES)

#: r(z) -> (r (nz,), J (nz, nz)) [the residual and its Jacobian, dr_k/dz_i in row k, column i].
Residual = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


@lru_cache(maxsize=1)
def _library() -> ctypes.CDLL:
    """The compiled search (built into the cache on first use)."""
    from .mpc.codegen import cache_dir

    source = SOURCE.read_text()
    header = (SOURCE_FOLDER / "rest_state.h").read_text()
    digest = hashlib.sha256((source + header + " ".join(FLAGS)).encode()).hexdigest()[:20]
    library = cache_dir() / f"rest_state_{digest}.so"
    if not library.exists():
        reason = build_shared_library(source, library, FLAGS, include=(SOURCE_FOLDER,))
        if reason:
            raise CosimError(f"the rest-state search ({SOURCE}) could not be compiled: {reason}")
    loaded = ctypes.CDLL(str(library))
    loaded.cosim_find_root.argtypes = [_RESIDUAL, ctypes.c_void_p, ctypes.c_int, _DOUBLES]
    loaded.cosim_find_root.restype = ctypes.c_int
    return loaded


def find_root(residual: Residual, guess: np.ndarray) -> np.ndarray | None:
    """The root of ``residual`` from ``guess`` found by csrc/rest_state.c, or None if it found none."""
    z = np.array(guess, dtype=float)
    nz = len(z)
    if not 1 <= nz <= MAX_UNKNOWNS:
        raise CosimError(f"the rest-state search takes 1 to {MAX_UNKNOWNS} unknowns, got {nz}")

    def evaluate(_context, z_pointer, r_pointer, j_pointer) -> int:
        try:
            r, jacobian = residual(np.ctypeslib.as_array(z_pointer, (nz,)).copy())
            np.ctypeslib.as_array(r_pointer, (nz,))[:] = np.asarray(r, dtype=float).ravel()
            np.ctypeslib.as_array(j_pointer, (nz * nz,))[:] = np.asarray(jacobian, dtype=float).ravel(order="F")
        except Exception:  # noqa: BLE001 - an exception must not cross into C: the search then fails
            return 1
        return 0

    callback = _RESIDUAL(evaluate)
    status = _library().cosim_find_root(callback, None, nz, z.ctypes.data_as(_DOUBLES))
    return z if status == 0 else None
