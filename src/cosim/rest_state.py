"""The rest-state search from Python: the C of csrc/rest_state.c (the root finder) and csrc/rest_search.c (which
starts can hold a rest state, which states are physical, the search over the guesses), compiled once and called
by ctypes.

BalloonPlant.fmu compiles the same files into its binary (fmus/native), so cosim.equilibrium and the
native plant find their rest states, and refuse starts and states, with one implementation written in C. The
library is built on first use into the compile cache (cosim.mpc.codegen.cache_dir), named after the
SHA-256 of the sources; building needs a C compiler (cosim.clib.c_compiler), as the FMUs' build does.
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable
from functools import lru_cache

import numpy as np

from .clib import CSRC_FOLDER, ProjectLibrary
from .errors import CosimError

SOURCE_FOLDER = CSRC_FOLDER
REST_SEARCH = ProjectLibrary("rest_state", (SOURCE_FOLDER / "rest_state.c", SOURCE_FOLDER / "rest_search.c"),
                             (SOURCE_FOLDER / "rest_state.h", SOURCE_FOLDER / "rest_search.h"))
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

    library, reason = REST_SEARCH.find((), cache_dir())
    if reason:
        raise CosimError(f"the rest-state search ({SOURCE_FOLDER}) could not be compiled: {reason}")
    loaded = ctypes.CDLL(str(library))
    loaded.cosim_find_root.argtypes = [_RESIDUAL, ctypes.c_void_p, ctypes.c_int, _DOUBLES]
    loaded.cosim_find_root.restype = ctypes.c_int
    loaded.cosim_start_problems.argtypes = [ctypes.c_int, _DOUBLES, _DOUBLES, ctypes.POINTER(RestLimits),
                                            ctypes.c_char_p, ctypes.c_size_t]
    loaded.cosim_limit_problems.argtypes = [ctypes.c_int, _DOUBLES, _DOUBLES, ctypes.POINTER(RestLimits), ctypes.c_int,
                                            ctypes.c_int, ctypes.c_char_p, ctypes.c_size_t]
    loaded.cosim_rest_search.argtypes = [ctypes.POINTER(_RestModel), ctypes.POINTER(RestLimits), _DOUBLES,
                                         ctypes.c_char_p, ctypes.c_size_t]
    for name in ("cosim_start_problems", "cosim_limit_problems", "cosim_rest_search"):
        getattr(loaded, name).restype = ctypes.c_int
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


class RestLimits(ctypes.Structure):
    """The limits a state is checked against (csrc/rest_search.h's RestLimits) [m, N, m, m, m]."""

    _fields_ = [("robot_radius", ctypes.c_double), ("max_tension", ctypes.c_double),
                ("max_stretch", ctypes.c_double), ("tether_length", ctypes.c_double),
                ("radius_cos_e", ctypes.c_double)]


#: Problem texts are at most this long (the C writes into a buffer of this size).
TEXT_SIZE = 4096
#: What the search needs of a model: z0 of the guess turned ``turns`` times; the residual of configuration
#: ``mode`` (0 hanging, 1 resting); at unknowns z, the ground's force on the payload [N], the clearances c
#: (1 + 2 n) and the tensions and stretches (2 n) of ``limit_problems``.
Guess = Callable[[int], np.ndarray]
Examine = Callable[[np.ndarray], tuple[float, np.ndarray, np.ndarray]]


def _lines(buffer: ctypes.Array, count: int) -> list[str]:
    return buffer.value.decode().split("\n") if count > 0 else []


def start_problems(n: int, geometry: np.ndarray, xy: np.ndarray, limits: RestLimits) -> list[str]:
    """Why robots at ``xy`` (n x 2) [m] cannot hold a taut rest state (csrc/rest_search.c; empty: they may), from
    ``geometry``, plant_start_geometry's value."""
    g = np.ascontiguousarray(geometry, dtype=float).ravel()
    positions = np.ascontiguousarray(xy, dtype=float).ravel()
    text = ctypes.create_string_buffer(TEXT_SIZE)
    count = _library().cosim_start_problems(n, g.ctypes.data_as(_DOUBLES), positions.ctypes.data_as(_DOUBLES),
                                            ctypes.byref(limits), text, TEXT_SIZE)
    return _lines(text, count)


def limit_problems(n: int, clearances: np.ndarray, tensions_stretches: np.ndarray, limits: RestLimits,
                   at_rest: bool) -> list[str]:
    """What makes a state non-physical (csrc/rest_search.c; empty: nothing): ``clearances``, plant_clearances'
    value; ``tensions_stretches``, each tether's tension [N] and stretch [m]; ``at_rest``: also taut and outwards."""
    c = np.ascontiguousarray(clearances, dtype=float).ravel()
    ts = np.ascontiguousarray(tensions_stretches, dtype=float).ravel()
    text = ctypes.create_string_buffer(TEXT_SIZE)
    count = _library().cosim_limit_problems(n, c.ctypes.data_as(_DOUBLES), ts.ctypes.data_as(_DOUBLES),
                                            ctypes.byref(limits), int(at_rest), 0, text, TEXT_SIZE)
    return _lines(text, count)


def rest_search(n: int, nz: int, guess: Guess, residuals: tuple[Residual, Residual], examine: Examine,
                limits: RestLimits) -> tuple[np.ndarray | None, str]:
    """(z, "") of the first physical rest state csrc/rest_search.c finds, or (None, the first found state's first
    problem, "" if it found no root). CosimError if a callback failed (the model could not be evaluated)."""
    if not 1 <= nz <= MAX_UNKNOWNS:
        raise CosimError(f"the rest-state search takes 1 to {MAX_UNKNOWNS} unknowns, got {nz}")
    failures: list[str] = []

    def guarded(compute):
        def call(*args) -> int:
            try:
                compute(*args)
            except Exception as error:  # noqa: BLE001 - an exception must not cross into C: the search then fails
                failures.append(f"{type(error).__name__}: {error}")
                return 1
            return 0
        return call

    def write(pointer, values, size: int) -> None:
        np.ctypeslib.as_array(pointer, (size,))[:] = np.asarray(values, dtype=float).ravel(order="F")

    def on_guess(_context, turns, z_pointer) -> None:
        write(z_pointer, guess(int(turns)), nz)

    def residual_of(residual: Residual):
        def evaluate(_context, z_pointer, r_pointer, j_pointer) -> None:
            r, jacobian = residual(np.ctypeslib.as_array(z_pointer, (nz,)).copy())
            write(r_pointer, r, nz)
            write(j_pointer, jacobian, nz * nz)
        return evaluate

    def on_examine(_context, z_pointer, ground_pointer, c_pointer, ts_pointer) -> None:
        ground, c, ts = examine(np.ctypeslib.as_array(z_pointer, (nz,)).copy())
        ground_pointer[0] = float(ground)
        write(c_pointer, c, 1 + 2 * n)
        write(ts_pointer, ts, 2 * n)

    model = _RestModel(None, n, nz, _GUESS(guarded(on_guess)),
                       (_RESIDUAL * 2)(*(_RESIDUAL(guarded(residual_of(r))) for r in residuals)),
                       _EXAMINE(guarded(on_examine)))
    z = np.zeros(MAX_UNKNOWNS)
    rejected = ctypes.create_string_buffer(TEXT_SIZE)
    status = _library().cosim_rest_search(ctypes.byref(model), ctypes.byref(limits), z.ctypes.data_as(_DOUBLES),
                                          rejected, TEXT_SIZE)
    if status < 0:
        raise CosimError(f"the rest-state search could not evaluate the model: {failures[0] if failures else status}")
    return (z[:nz].copy(), "") if status == 0 else (None, rejected.value.decode())


_GUESS = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_int, _DOUBLES)
_EXAMINE = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, _DOUBLES, _DOUBLES, _DOUBLES, _DOUBLES)


class _RestModel(ctypes.Structure):
    """csrc/rest_search.h's RestModel."""

    _fields_ = [("context", ctypes.c_void_p), ("n", ctypes.c_int), ("nz", ctypes.c_int), ("guess", _GUESS),
                ("residual", _RESIDUAL * 2), ("examine", _EXAMINE)]
