"""An FMU runs without this repository: a pythonfmu FMU brings the cosim library in its resources,
a native one is compiled C with its sources."""

from __future__ import annotations

import json
import subprocess
import sys
import zipfile

from .support import NATIVE_FMUS

SCRIPT = r"""
import json, sys
# Hide the project's own installation of cosim (editable finder or path entries).
sys.meta_path[:] = [f for f in sys.meta_path if "editable" not in str(getattr(f, "__module__", "")) + type(f).__module__]
sys.path[:] = [p for p in sys.path if not p.endswith("/src") and "__editable__" not in p]
try:
    import cosim
    raise SystemExit("cosim was importable before loading the FMU: " + cosim.__file__)
except ImportError:
    pass
from fmpy import simulate_fmu
result = simulate_fmu(sys.argv[1], stop_time=6.0, step_size=1.0, output=["ref.z"],
                      start_values={"controller.kind": "baseline"})
import cosim
print(json.dumps({"cosim": cosim.__file__, "z": float(result["ref.z"][-1])}))
sys.stdout.flush()
import os
os._exit(0)  # skip pythonfmu 0.7's exit-time use-after-free (see orchestrator.fmu.release_pythonfmu_state)
"""


NATIVE = NATIVE_FMUS  # they refuse at fmi2ExitInitializationMode with fmi2Error


def test_a_python_fmu_runs_with_the_library_it_carries(pythonfmu_fmus, tmp_path):
    completed = subprocess.run(
        [sys.executable, "-c", SCRIPT, str(pythonfmu_fmus["Mpc"])],
        capture_output=True, text=True, cwd=tmp_path, timeout=300, check=False,
    )
    assert completed.returncode == 0, completed.stderr[-2000:] + completed.stdout[-2000:]
    report = json.loads(completed.stdout.strip().splitlines()[-1])
    assert "/resources/cosim/" in report["cosim"]  # loaded from the FMU's own extracted resources
    assert report["z"] == 0.4  # the paper's second waypoint, from t = 5 s


def test_native_fmus_hold_a_binary_without_python_and_their_sources(built_fmus):
    for name in NATIVE:
        with zipfile.ZipFile(built_fmus[name]) as archive:
            names = set(archive.namelist())
            binary = archive.read(f"binaries/linux64/{name}.so")
        assert {"sources/buildDescription.xml", "sources/fmi2_cs.c", "sources/fmi2Functions.h"} <= names
        assert not any(n.startswith("resources/cosim") for n in names)
        assert b"Py_" not in binary and b"libpython" not in binary


def test_python_fmus_declare_their_requirements(pythonfmu_fmus):
    for name, path in pythonfmu_fmus.items():
        if name != "Mpc":
            continue
        with zipfile.ZipFile(path) as archive:
            requirements = archive.read("resources/requirements.txt").decode().split()
            names = {archive_name for archive_name in archive.namelist()}
        expected = {"numpy", "scipy", "casadi"}
        assert {r.split(">")[0] for r in requirements} == expected
        assert "resources/cosim/plant.py" in names and "resources/cosim/fmi/slave.py" in names
