"""A machine with Python and make but no C compiler: `cosim build` takes ``zig cc`` from the ziglang package
(cosim.clib.c_compiler; `make` installs it when no ``cc`` is found), and what it builds behaves as what the
system's ``cc`` builds: the paper's closed loop gives the same payload trajectory (measured: identical)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from cosim.clib import c_compiler

#: Executable names of C (and C++) compilers and preprocessors, hidden from PATH here.
COMPILER = re.compile(r"(cc|c89|c99|cpp|c\+\+|tcc|(.*-)?(gcc|g\+\+|cpp)(-[0-9.]+)?|clang.*)")
NATIVE = ("BalloonPlant", "Ugv", "Wind", "Profile", "Mpc")


def path_without_compilers(folder: Path) -> str:
    """A PATH of the venv's scripts and links to every other program on PATH but the C compilers."""
    folder.mkdir()
    for directory in os.environ["PATH"].split(os.pathsep):
        if not Path(directory).is_dir():
            continue
        for program in Path(directory).iterdir():
            link = folder / program.name
            if not COMPILER.fullmatch(program.name) and not link.exists() and os.access(program, os.X_OK):
                link.symlink_to(program)
    return os.pathsep.join([str(Path(sys.executable).parent), str(folder)])


def compiled_by(binary: bytes) -> str:
    """The compiler's identification in an ELF binary's .comment section ('GCC: ...', 'clang version ...')."""
    found = re.findall(rb"(GCC: \([^)]*\) [0-9.]+|clang version [0-9.]+)", binary)
    return ", ".join(sorted({f.decode() for f in found}))


def test_without_a_system_compiler_cosim_build_uses_zig_and_its_fmus_agree_with_cc(paper_ssp, tmp_path):
    from orchestrator.results import read_results
    from orchestrator.run import RunOptions, run

    env = {**os.environ, "PATH": path_without_compilers(tmp_path / "bin")}
    env.pop("CC", None)
    probe = subprocess.run([sys.executable, "-c", "from cosim.clib import c_compiler; print(c_compiler())"], env=env,
                           capture_output=True, text=True, check=True)
    assert "ziglang" in probe.stdout, probe.stdout  # the system's cc is hidden: the registry's compiler is taken
    done = subprocess.run([sys.executable, "-m", "balloon_app", "build", "--out", str(tmp_path / "build")], env=env,
                          capture_output=True, text=True, timeout=1200)
    assert done.returncode == 0, done.stderr[-3000:]
    fmus = tmp_path / "build" / "fmus"
    for name in NATIVE:
        with zipfile.ZipFile(fmus / f"{name}.fmu") as archive:
            assert "clang" in compiled_by(archive.read(f"binaries/linux64/{name}.so")), name
    assert "clang" in compiled_by((tmp_path / "build" / "firmware" / "ugv-firmware-sim").read_bytes())
    runs = {}
    for label, archive in (("cc", paper_ssp), ("zig", tmp_path / "build" / "scenarios" / "paper_closed_loop.ssp")):
        assert run(archive, RunOptions(out=tmp_path / label)).status == "completed"
        runs[label] = read_results(tmp_path / label)
    assert len(runs["cc"]["time"]) == len(runs["zig"]["time"])
    # to the bit: no build fuses multiply-adds (-ffp-contract=off), which zig's, targeting this CPU, did (the MPC's
    # C numerics then moved the payload 1e-12 m off cc's)
    for axis in "xyz":
        np.testing.assert_array_equal(runs["zig"][f"plant.payload.{axis}"], runs["cc"][f"plant.payload.{axis}"])


def test_no_compiler_at_all_is_said_in_one_line(tmp_path, monkeypatch):
    """No $CC, no cc and no ziglang: the native build names what it looked for."""
    import importlib.util

    from cosim.clib import no_compiler_reason

    monkeypatch.setenv("PATH", str(tmp_path))
    monkeypatch.delenv("CC", raising=False)
    real_find_spec = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "ziglang" else real_find_spec(name, *a))
    assert c_compiler() is None
    assert "no `cc` on PATH" in no_compiler_reason() and "ziglang" in no_compiler_reason()
    monkeypatch.setenv("CC", "no-such-compiler -O2")
    assert c_compiler() is None and "'no-such-compiler -O2'" in no_compiler_reason()


@pytest.mark.parametrize("given, expected", [("cc", ["cc"]), ("cc -m64", ["cc", "-m64"])])
def test_cc_from_the_environment_is_split_as_a_shell_would(monkeypatch, given, expected):
    monkeypatch.setenv("CC", given)
    assert c_compiler() == expected
