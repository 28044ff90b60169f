"""Compile C into a shared library, atomically, for the model library's code that runs as compiled C.

Used for CasADi's generated C (cosim.mpc.codegen) and for the C the library is written in
(cosim.rest_state: the rest-state search, src/cosim/csrc). Compiler: $CC, else cc.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

COMPILE_TIMEOUT_S = 600.0


def build_shared_library(source: str, library: Path, flags: tuple[str, ...],
                         include: tuple[Path, ...] = ()) -> str:
    """Compile the C ``source`` into ``library`` (written atomically: a concurrent builder finds a whole
    library or none); return '' on success, else why it failed (no compiler, the compiler's message)."""
    compiler = os.environ.get("CC", "cc")
    if shutil.which(compiler) is None:
        return f"no C compiler ({compiler!r} not on PATH)"
    try:
        library.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=library.parent) as work:
            c_file, so_file = Path(work, "f.c"), Path(work, "f.so")
            c_file.write_text(source)
            command = [compiler, *flags, *(f"-I{folder}" for folder in include), "-o", str(so_file), str(c_file), "-lm"]
            done = subprocess.run(command, capture_output=True, text=True, timeout=COMPILE_TIMEOUT_S, check=False)
            if done.returncode != 0:
                return f"{compiler} failed: {done.stderr.strip()[-400:]}"
            os.replace(so_file, library)
    except (OSError, subprocess.SubprocessError) as error:
        return f"compiling into {library.parent} failed: {error}"
    return ""
