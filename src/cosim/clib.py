"""Compile C into a shared library, atomically, for the model library's code that runs as compiled C.

Used for CasADi's generated C (cosim.mpc.codegen) and for the C the library is written in
(cosim.rest_state: the rest-state search, src/cosim/csrc), and by the FMU build (fmus/native) and the
firmware's host simulation. Compiler (``c_compiler``): $CC, else ``cc``, else the ``zig cc`` of the ziglang
package (a C compiler from the package registry: ``pip install ziglang``, which `make` does when no ``cc``
is found).
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

COMPILE_TIMEOUT_S = 600.0
#: The model library's own C (the rest-state search, the MPC's numerics).
CSRC_FOLDER = Path(__file__).resolve().parent / "csrc"


def c_compiler() -> list[str] | None:
    """The C compiler's command line (module docstring): $CC (split as a shell would), else ``cc`` if it is on
    PATH, else ``python -m ziglang cc`` if the ziglang package is installed; None if there is none."""
    given = os.environ.get("CC", "").strip()
    if given:
        command = shlex.split(given)
        return command if shutil.which(command[0]) is not None else None
    if shutil.which("cc") is not None:
        return ["cc"]
    if importlib.util.find_spec("ziglang") is not None:
        return [sys.executable, "-m", "ziglang", "cc"]
    return None


def no_compiler_reason() -> str:
    """Why c_compiler found none, naming what was looked for."""
    given = os.environ.get("CC", "").strip()
    if given:
        return f"no C compiler: CC = {given!r} is not on PATH"
    return "no C compiler: no `cc` on PATH and no ziglang package (`pip install ziglang` brings `zig cc`)"


def build_shared_library(source: str, library: Path, flags: tuple[str, ...],
                         include: tuple[Path, ...] = ()) -> str:
    """Compile the C ``source`` into ``library`` (written atomically: a concurrent builder finds a whole
    library or none); return '' on success, else why it failed (no compiler, the compiler's message)."""
    compiler = c_compiler()
    if compiler is None:
        return no_compiler_reason()
    try:
        library.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=library.parent) as work:
            c_file, so_file = Path(work, "f.c"), Path(work, "f.so")
            c_file.write_text(source)
            command = [*compiler, *flags, *(f"-I{folder}" for folder in include), "-o", str(so_file), str(c_file), "-lm"]
            done = subprocess.run(command, capture_output=True, text=True, timeout=COMPILE_TIMEOUT_S, check=False)
            if done.returncode != 0:
                return f"{' '.join(compiler)} failed: {done.stderr.strip()[-400:]}"
            os.replace(so_file, library)
    except (OSError, subprocess.SubprocessError) as error:
        return f"compiling into {library.parent} failed: {error}"
    return ""


#: Flags of the model library's own C (src/cosim/csrc), compiled as one shared library per purpose. No fused
#: multiply-adds: `zig cc` targets the machine's CPU (FMA) and would round differently from cc's build.
PROJECT_FLAGS = ("-O3", "-shared", "-fPIC", "-std=c99", "-ffp-contract=off")


@dataclass(frozen=True)
class ProjectLibrary:
    """A shared library of the model library's own C: ``sources`` compiled as one translation unit (their statics
    may differ) with ``headers`` on the include path, named ``{name}_{digest}.so`` after the SHA-256 of the
    sources, headers and flags, so that a changed source is never mixed with an old build."""

    name: str
    sources: tuple[Path, ...]
    headers: tuple[Path, ...]
    flags: tuple[str, ...] = PROJECT_FLAGS

    def source(self) -> str:
        """The one translation unit: the sources, concatenated."""
        return "\n".join(path.read_text() for path in self.sources)

    def file_name(self) -> str:
        """The library's file name (the class docstring)."""
        headers = "".join(path.read_text() for path in self.headers)
        digest = hashlib.sha256((self.source() + headers + " ".join(self.flags)).encode()).hexdigest()[:20]
        return f"{self.name}_{digest}.so"

    def compile_into(self, folder: Path) -> tuple[Path, str]:
        """(library, reason): compiled into ``folder`` unless it is there already; reason '' on success."""
        library = Path(folder) / self.file_name()
        if library.exists():
            return library, ""
        include = tuple(sorted({path.parent for path in self.headers}))
        return library, build_shared_library(self.source(), library, self.flags, include=include)

    def find(self, prebuilt: tuple[Path, ...], cache: Path) -> tuple[Path, str]:
        """(library, reason): from the first read-only ``prebuilt`` folder that has it (an FMU's resources, made at
        the build), else from ``cache``, compiled there on first use."""
        name = self.file_name()
        found = next((Path(f) / name for f in prebuilt if (Path(f) / name).is_file()), None)
        return (found, "") if found is not None else self.compile_into(cache)
