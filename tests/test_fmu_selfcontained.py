"""An FMU runs without this repository: it brings the cosim library in its resources."""

from __future__ import annotations

import json
import subprocess
import sys
import zipfile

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
result = simulate_fmu(sys.argv[1], stop_time=1.0, step_size=0.05, output=["payload.z", "tether1.tension"])
import cosim
print(json.dumps({"cosim": cosim.__file__, "z": float(result["payload.z"][-1]), "t": float(result["tether1.tension"][-1])}))
sys.stdout.flush()
import os
os._exit(0)  # skip pythonfmu 0.7's exit-time use-after-free (see orchestrator.fmu.release_pythonfmu_state)
"""


def test_plant_fmu_runs_with_the_library_it_carries(built_fmus, tmp_path):
    completed = subprocess.run(
        [sys.executable, "-c", SCRIPT, str(built_fmus["BalloonPlant"])],
        capture_output=True, text=True, cwd=tmp_path, timeout=300,
    )
    assert completed.returncode == 0, completed.stderr[-2000:] + completed.stdout[-2000:]
    report = json.loads(completed.stdout.strip().splitlines()[-1])
    assert "/resources/cosim/" in report["cosim"]  # loaded from the FMU's own extracted resources
    assert 0.3 < report["z"] < 0.6 and report["t"] > 1.0


def test_fmus_declare_their_requirements(built_fmus):
    for path in built_fmus.values():
        with zipfile.ZipFile(path) as archive:
            requirements = archive.read("resources/requirements.txt").decode().split()
            names = {archive_name for archive_name in archive.namelist()}
        assert {r.split(">")[0] for r in requirements} == {"numpy", "scipy", "casadi", "osqp", "daqp", "threadpoolctl", "cobs", "pyserial"}
        assert "resources/cosim/plant.py" in names and "resources/cosim/fmi/slave.py" in names
