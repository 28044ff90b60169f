"""Compile CasADi functions to C once per machine, and load them from a cache.

``compiled(fn)`` generates C code for ``fn`` (casadi.CodeGenerator), compiles it
with the system C compiler into a shared library named after the SHA-256 of the
code, and returns the loaded ``casadi.external``. The same model and settings give
the same code, so the library is built once and reused by every later process
(an FMU instance, a campaign run); read-only ``prebuilt`` folders (Mpc.fmu's
resources/compiled, made by the build) are looked in first. Without a compiler, or if compiling fails, the
function is returned unchanged (CasADi's virtual machine evaluates it, slower:
bench/mpc_solve_time.py --ablation) and ``CompileReport.reason`` says why.

Cache folder: $COSIM_JIT_CACHE, else $XDG_CACHE_HOME/balloon-cosim/jit, else
~/.cache/balloon-cosim/jit. Compiler: cosim.clib.c_compiler. Flags: -O1 (in a trial -O2
compiled longer for little gain), no fused multiply-adds (-ffp-contract=off: every compiler rounds alike).
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from ..clib import build_shared_library

COMPILE_FLAGS = ("-O1", "-shared", "-fPIC", "-ffp-contract=off")


@dataclass(frozen=True)
class CompileReport:
    """What ``compiled`` did: ``library`` is the shared object used, or None with the ``reason``."""

    name: str
    library: Path | None
    built: bool = False
    reason: str = ""


def compile_notes(reports: list[CompileReport]) -> list[str]:
    """What the model code costs, for a log: compiled now (not found compiled), or not compiled at all (CasADi's
    interpreter, slower, with the reason)."""
    notes = []
    for report in reports:
        if report.library is None:
            notes.append(f"{report.name} runs in CasADi's interpreter (slower): {report.reason}")
        elif report.built:
            notes.append(f"{report.name} compiled on first use into {report.library}")
    return notes


def cache_dir() -> Path:
    """The folder of compiled libraries (see the module docstring)."""
    if os.environ.get("COSIM_JIT_CACHE"):
        return Path(os.environ["COSIM_JIT_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "balloon-cosim" / "jit"


def generate_c(fn: ca.Function) -> str:
    """The C source of ``fn`` and its derivatives-free entry points."""
    with tempfile.TemporaryDirectory() as work:
        name = f"{fn.name()}.c"
        generator = ca.CodeGenerator(name, {"with_header": False})
        generator.add(fn)
        previous = os.getcwd()
        os.chdir(work)
        try:
            generator.generate()
            return Path(work, name).read_text()
        finally:
            os.chdir(previous)


def library_name(fn: ca.Function) -> str:
    """The file name of ``fn``'s compiled library: its name and a digest of its serialisation (deterministic, and
    faster to make than its C source), the flags and the CasADi version."""
    digest = hashlib.sha256((fn.serialize() + " ".join(COMPILE_FLAGS) + ca.__version__).encode()).hexdigest()[:20]
    return f"{fn.name()}_{digest}.so"


def compile_into(fn: ca.Function, folder: Path) -> tuple[Path, bool, str]:
    """(library, built, reason): ``fn`` compiled into ``folder`` unless its library is there; reason "" on success."""
    library = folder / library_name(fn)
    if library.exists():
        return library, False, ""
    reason = build_shared_library(generate_c(fn), library, COMPILE_FLAGS)
    return library, not reason, reason


def compiled(fn: ca.Function, folder: Path | None = None, prebuilt: tuple[Path, ...] = ()) -> tuple[ca.Function, CompileReport]:
    """``fn`` compiled to machine code, or ``fn`` itself with the reason it is not: its library from the first of
    the read-only ``prebuilt`` folders that has it (Mpc.fmu's, made at the build), else from the cache ``folder``
    (default ``cache_dir()``), built there if missing."""
    name = library_name(fn)
    found = next((Path(f) / name for f in prebuilt if (Path(f) / name).is_file()), None)
    built = False
    if found is None:
        found, built, reason = compile_into(fn, cache_dir() if folder is None else folder)
        if reason:
            return fn, CompileReport(fn.name(), None, False, reason)
    try:
        return ca.external(fn.name(), str(found)), CompileReport(fn.name(), found, built)
    except RuntimeError as error:
        return fn, CompileReport(fn.name(), None, False, f"loading {found} failed: {error}")


class DenseCall:
    """Calls a casadi Function on numpy arrays through bound buffers, without DM conversions.

    Inputs and outputs must be dense (see ``densified``). An input given with the
    rows of one instance of a mapped function (a column) is repeated over the
    columns, as casadi does. Each call copies the inputs in and returns copies of
    the outputs with their 2-D shapes.
    """

    def __init__(self, fn: ca.Function):
        self.function = fn
        self._buffer, self._evaluate = fn.buffer()
        # casadi binds 1-D C-contiguous buffers; the 2-D column-major views share their memory
        self._inputs = [np.zeros(fn.numel_in(i)) for i in range(fn.n_in())]
        self._outputs = [np.zeros(fn.numel_out(i)) for i in range(fn.n_out())]
        self._input_shapes = [fn.size_in(i) for i in range(fn.n_in())]
        self._output_shapes = [fn.size_out(i) for i in range(fn.n_out())]
        for i, array in enumerate(self._inputs):
            self._buffer.set_arg(i, memoryview(array))
        for i, array in enumerate(self._outputs):
            self._buffer.set_res(i, memoryview(array))

    def __call__(self, *args: np.ndarray) -> list[np.ndarray]:
        """Evaluate the compiled function (the casadi Function's inputs and outputs)."""
        for target, shape, value in zip(self._inputs, self._input_shapes, args, strict=True):
            view = target.reshape(shape, order="F")
            value = np.asarray(value, dtype=float)
            view[...] = np.reshape(value, shape if value.size == target.size else (shape[0], -1))
        self._evaluate()
        return [array.reshape(shape, order="F").copy() for array, shape in zip(self._outputs, self._output_shapes)]

    def stacked(self, instances: int, *args: np.ndarray) -> list[np.ndarray]:
        """The outputs of a function mapped over ``instances``, each as (instances, c, r) for an
        instance output of r rows and c columns: instance k's output transposed (C order, no
        transposing copy: a function that returns M' gives the stack of M)."""
        self(*args)
        return [array.reshape(instances, -1, shape[0]).copy() for array, shape in zip(self._outputs, self._output_shapes)]


def densified(fn: ca.Function) -> ca.Function:
    """``fn`` with every output dense (structural zeros stored), as DenseCall needs."""
    inputs = fn.sx_in() if fn.is_a("SXFunction") else fn.mx_in()
    outputs = fn.call(inputs)
    return ca.Function(fn.name(), inputs, [ca.densify(o) for o in outputs], fn.name_in(), fn.name_out())
