"""FMUs under hosts other than the orchestrator: plain fmpy, its FMU2Slave, many fresh processes.

Each case runs in its own Python process, as a user's script would: a crash
(segmentation fault, abort at exit) shows as a non-zero exit code.
"""

from __future__ import annotations

import re
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from .support import NATIVE_FMUS

README = Path(__file__).resolve().parent.parent / "README.md"

NATIVE = NATIVE_FMUS  # they refuse at fmi2ExitInitializationMode with fmi2Error

#: One parameter per FMU and a value its FMU refuses (each > 0 by declaration).
REFUSED = {
    "BalloonPlant": ("balloon.mass", -1.0),
    "Ugv": ("a_max", -1.0),
    "Wind": ("time_constant", -1.0),
    "Profile": ("t_accel", -1.0),
    "Mpc": ("mpc.sample_time", -1.0),
    "UgvSerialBridge": ("a_max", -1.0),
}

SLAVE = """
import sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

import atexit, shutil, tempfile
path, name, value = sys.argv[1], sys.argv[2], float(sys.argv[3])
md = read_model_description(path)
unzipped = extract(path, unzipdir=tempfile.mkdtemp(prefix="fmu-host-test-"))
atexit.register(shutil.rmtree, unzipped, True)
refs = {v.name: v.valueReference for v in md.modelVariables}
messages = []

def slave(instance):
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName=instance)
    fmu.instantiate(loggingOn=True, callbacks=None)
    return fmu
"""


def python(code: str, *args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=timeout,
                          check=False)


@pytest.mark.parametrize("fmu", sorted(REFUSED))
def test_an_invalid_parameter_raises_under_plain_fmpy(fmu, built_fmus):
    """Native FMUs fail fmi2ExitInitializationMode with fmi2Error. pythonfmu can fail a call only with
    fmi2Fatal, which libcosim turns into std::terminate at fmi2ExitInitializationMode: those log the refusal
    there and raise it from the first doStep."""
    name, value = REFUSED[fmu]
    code = ("import sys\nfrom fmpy import simulate_fmu\n"
            "try:\n"
            "    simulate_fmu(sys.argv[1], stop_time=1.0, step_size=0.05, start_values={sys.argv[2]: float(sys.argv[3])})\n"
            "except Exception as error:\n"
            "    print('raised:', error)\n"
            "else:\n"
            "    print('no error')\n")
    done = python(code, str(built_fmus[fmu]), name, str(value))
    assert done.returncode == 0, done.stderr[-2000:]
    expected = "fmi2ExitInitializationMode failed with status 3 (error)" if fmu in NATIVE else \
        "fmi2DoStep failed with status 4 (fatal)"
    assert f"raised: {expected}" in done.stdout, done.stdout
    if fmu in NATIVE:  # fmpy prints the errors an FMU logs (pythonfmu ones log only with debug_logging)
        assert f"{name} = {value}: must be a finite number > 0" in done.stdout


@pytest.mark.parametrize("fmu", sorted(REFUSED))
def test_a_refused_instance_is_freed_without_crashing_the_host(fmu, built_fmus):
    """Ten instances, every other one refused (at its first doStep), each freed: the process exits 0."""
    name, value = REFUSED[fmu]
    code = SLAVE + """
for k in range(10):
    fmu = slave(f"i{k}")
    if k % 2 == 0:
        fmu.setReal([refs[name]], [value])
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    try:
        fmu.exitInitializationMode()
        fmu.doStep(0.0, 0.05)
        fmu.terminate()
    except Exception as error:
        assert (k % 2 == 0 or sys.argv[4] == "needs-a-robot") and ("fatal" in str(error) or "error" in str(error)), \
            (k, error)
    fmu.freeInstance()
print("freed 10")
"""
    robot = "needs-a-robot" if fmu == "UgvSerialBridge" else "alone"  # the bridge without a port refuses too
    done = python(code, str(built_fmus[fmu]), name, str(value), robot)
    assert done.returncode == 0 and "freed 10" in done.stdout, done.stderr[-2000:]


def _stepped(fmu_path: Path, body: str) -> subprocess.CompletedProcess:
    code = SLAVE + """
fmu = slave("s")
fmu.setupExperiment(startTime=0.0)
fmu.enterInitializationMode()
fmu.exitInitializationMode()
""" + body + """
fmu.terminate()
fmu.freeInstance()
"""
    return python(code, str(fmu_path), "unused", "0")


def test_a_do_step_far_too_long_is_refused_at_once_with_the_limit(built_fmus):
    done = _stepped(built_fmus["BalloonPlant"], """
try:
    fmu.doStep(0.0, 1e6)
    print("accepted")
except Exception as error:
    print("refused:", error)
""")
    assert done.returncode == 0, done.stderr[-2000:]
    assert "refused: fmi2DoStep failed with status 3 (error)" in done.stdout  # the native plant
    assert "communication step size = 1e+06 s at t = 0 s: longer than this FMU integrates in one doStep (20 s)" \
        in done.stdout + done.stderr


@pytest.mark.parametrize("fmu", ["BalloonPlant", "Ugv", "Wind", "Profile"])
def test_a_do_step_that_does_not_start_at_the_fmu_time_is_refused(fmu, built_fmus):
    done = _stepped(built_fmus[fmu], """
fmu.doStep(0.0, 0.05)
try:
    fmu.doStep(0.5, 0.05)
    print("accepted")
except Exception as error:
    print("refused:", error)
""")
    assert done.returncode == 0, done.stderr[-2000:]
    status = "3 (error)" if fmu in NATIVE else "2 (discard)"
    assert f"refused: fmi2DoStep failed with status {status}" in done.stdout
    assert "Step from t = 0.5 s, but the FMU is at t = 0.05 s" in done.stdout + done.stderr  # fmi2DoStep or doStep


def readme_fmpy_example(fmu_dir: Path) -> str:
    """The README's fmpy lines of 'Using the FMUs in other tools', with the built FMUs' folder."""
    section = README.read_text().split("## Using the FMUs in other tools", 1)[1]
    block = next(b for b in re.findall(r"```python\n(.*?)```", section, re.S) if "simulate_fmu(" in b)
    lines = [line.strip() for line in block.splitlines() if "fmpy" in line or "simulate_fmu(" in line]
    return "\n".join(lines).replace("build/fmus/", f"{fmu_dir}/")


def test_the_readme_fmu_example_exits_cleanly_in_100_fresh_processes(built_fmus):
    code = readme_fmpy_example(built_fmus["Ugv"].parent)
    assert "simulate_fmu(" in code
    with ThreadPoolExecutor(max_workers=2) as pool:
        codes = list(pool.map(lambda _: python(code).returncode, range(100)))
    assert codes == [0] * 100, {c: codes.count(c) for c in set(codes)}


def test_mpc_under_plain_fmpy_exits_cleanly_in_30_fresh_processes(built_fmus):
    """Mpc.fmu under plain fmpy, 30 fresh processes: each exits 0 (as the pythonfmu Mpc.fmu, about one process in
    60 once aborted at exit)."""
    code = ("import sys\nfrom fmpy import simulate_fmu\n"
            "simulate_fmu(sys.argv[1], stop_time=3.0, step_size=1.0, start_values={'controller.kind': 'baseline'})\n")
    with ThreadPoolExecutor(max_workers=2) as pool:
        codes = list(pool.map(lambda _: python(code, str(built_fmus["Mpc"])).returncode, range(30)))
    assert codes == [0] * 30, {c: codes.count(c) for c in set(codes)}
