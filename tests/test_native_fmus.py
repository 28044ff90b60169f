"""Native FMUs in any host: C programs with an empty environment (one FMU; the whole closed loop), fmpy and
libcosim without this project, a rebuild from the shipped sources, valgrind."""

from __future__ import annotations

import importlib.util
import re
import shutil
import subprocess
import sys
import venv
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from balloon_app.build import pack_source

from cosim.parameters import UgvParams

from .support import NATIVE_FMUS


HOST_SOURCE = Path(__file__).resolve().parent / "c_host" / "host.c"
NATIVE = NATIVE_FMUS
#: Real inputs or parameters that make each native FMU move (the rest would leave it still).
MOVING = {"Ugv": {"ax": 0.05}, "BalloonPlant": {"ugv1.vx": 0.05}, "Wind": {"intensity": 0.3, "mean_x": 1.0},
          "Profile": {"amplitude": 0.04, "start": 0.2},
          "Mpc": {"balloon.z": 3.0, "payload.z": 0.4, "ugv1.x": 3.5, "ugv2.x": -1.75, "ugv2.y": 3.03, "ugv3.x": -1.75,
                  "ugv3.y": -3.03, "mpc.sample_time": 0.25}}


def unpacked(fmu: Path, folder: Path) -> Path:
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(folder)
    return folder


#: Outputs that are measured wall times, not results.
WALL_TIME_OUTPUTS = {"solve_time"}
C_MASTER = Path(__file__).resolve().parent.parent / "examples" / "c_master"


def compiled_c_program(source: Path, out: Path) -> Path:
    """A C program of tests/c_host compiled against fmpy's FMI headers."""
    import fmpy

    headers = Path(fmpy.__file__).parent / "c-code"
    subprocess.run(["cc", "-std=c99", "-Wall", "-Werror", "-I", str(headers), "-o", str(out), str(source), "-ldl"],
                   check=True, capture_output=True, text=True)
    return out


@pytest.fixture(scope="module")
def host(tmp_path_factory) -> Path:
    """tests/c_host/host.c compiled against the FMI headers the FMU ships."""
    return compiled_c_program(HOST_SOURCE, tmp_path_factory.mktemp("host") / "host")


def test_the_c_master_example_runs_the_papers_closed_loop_with_an_empty_environment(built_fmus, tmp_path):
    """examples/c_master as the README runs it: the paper's whole closed loop (BalloonPlant, three Ugv, Mpc: every
    FMU native) in master.c, a master in C under `env -i` (no Python anywhere), with orchestrator.master's Jacobi
    call sequence: the payload's trajectory over the 40 s equals `cosim run`'s within 1e-9 m, and the task is done
    (within 3 cm of the last waypoint, 1, -1, 0.1 m, from 30 s on)."""
    from orchestrator.results import read_results
    from orchestrator.run import RunOptions, run

    from balloon_app.library import SCENARIO_SOURCES

    archive = pack_source(SCENARIO_SOURCES / "paper_closed_loop.toml", built_fmus["Ugv"].parent, tmp_path / "paper.ssp")
    done = subprocess.run([sys.executable, str(C_MASTER / "run.py"), str(archive), "--out", str(tmp_path / "c")],
                          capture_output=True, text=True, timeout=600, check=False)
    assert done.returncode == 0, done.stderr[-3000:]
    ours = read_results_csv(tmp_path / "c" / "results.csv")
    result = run(archive, RunOptions(out=tmp_path / "run"))
    assert result.status == "completed"
    theirs = read_results(tmp_path / "run")
    assert ours["time"].shape == theirs["time"].shape and np.abs(ours["time"] - theirs["time"]).max() < 1e-9
    for axis in "xyz":
        column = f"plant.payload.{axis}"
        assert np.abs(ours[column] - theirs[column]).max() <= 1e-9, column
    settled = ours["time"] >= 30.0
    error = np.sqrt((ours["plant.payload.x"][settled] - 1.0) ** 2 + (ours["plant.payload.y"][settled] + 1.0) ** 2 +
                    (ours["plant.payload.z"][settled] - 0.1) ** 2)
    assert error.max() < 0.03


def read_results_csv(path: Path) -> dict[str, np.ndarray]:
    """A CSV file with a header row, as columns."""
    header, *rows = path.read_text().splitlines()
    table = np.array([[float(v) for v in row.split(",")] for row in rows])
    return {name: table[:, k] for k, name in enumerate(header.split(","))}


@pytest.mark.parametrize("plan, message", [
    ("fmu a b c d\n", "plan: cannot read"),
    ("".join(f"probe x {k}\n" for k in range(3)), "plan: no fmu x"),
    ("run 0 10 0\n", "plan: no run line"),
])
def test_the_c_master_refuses_a_bad_plan_with_exit_2_naming_it(tmp_path, plan, message):
    """master.c reads its plan first and refuses what it cannot run (exit 2, one line on stderr) before it
    instantiates anything."""
    spec = importlib.util.spec_from_file_location("c_master_run", C_MASTER / "run.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    master = module.compile_master(tmp_path / "master")
    (tmp_path / "plan.txt").write_text(plan)
    done = module.run_master(master, tmp_path / "plan.txt")
    assert done.returncode == 2 and message in done.stderr, done.stderr


def host_run(host: Path, fmu: Path, folder: Path, steps: int, step: float, values: dict[str, float],
             outputs: list[str], wrapper: tuple[str, ...] = (), cycles: int = 1, paced: bool = False
             ) -> tuple[subprocess.CompletedProcess, list[dict]]:
    """Run the C host on the FMU's binary with an empty environment (but CYCLES and PACE); returns (process, the
    first and last rows of the last cycle)."""
    md = read_model_description(str(fmu))
    refs = {v.name: v.valueReference for v in md.modelVariables}
    library = unpacked(fmu, folder) / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    command = [*wrapper, str(host), str(library), md.guid, str(steps), repr(step),
               *(f"{refs[n]}={v if isinstance(v, str) else repr(v)}" for n, v in values.items()), "--",
               *(str(refs[n]) for n in outputs)]
    done = subprocess.run(["env", "-i", f"CYCLES={cycles}", f"PACE={int(paced)}", *command], capture_output=True,
                          text=True, timeout=300, check=False)
    names = {str(refs[n]): n for n in outputs}
    rows = []
    for line in done.stdout.splitlines():
        time, *pairs = line.split()
        rows.append({"time": float(time), **{names[k]: float(v) for k, v in (p.split("=") for p in pairs)}})
    return done, rows


def test_a_c_host_with_an_empty_environment_runs_the_ugv(host, built_fmus, tmp_path):
    """From rest at x0 = 1 m with ax = 0.05 m/s^2 for 4 s: x = 1 + a t^2 / 2 = 1.4 m, vx = a t = 0.2 m/s;
    the wheels turn at vx / r = 4 rad/s (r = 0.05 m)."""
    done, rows = host_run(host, built_fmus["Ugv"], tmp_path, 80, 0.05, {"x0": 1.0, "ax": 0.05},
                          ["x", "vx", "wheel_fl", "applied_ax"])
    assert done.returncode == 0, done.stderr
    first, last = rows
    assert first["x"] == 1.0 and first["vx"] == 0.0
    assert last["x"] == pytest.approx(1.4, abs=1e-12) and last["vx"] == pytest.approx(0.2, abs=1e-12)
    assert last["wheel_fl"] == pytest.approx(4.0, abs=1e-9) and last["applied_ax"] == 0.05


def test_a_c_host_with_an_empty_environment_starts_the_plant_at_rest(host, built_fmus, tmp_path):
    """The default 3.5 m ring: a symmetric rest state (three equal tensions) that stays put over 2 s."""
    from cosim.equilibrium import static_equilibrium
    from cosim.parameters import PlantParams
    from cosim.plant import PlantModel
    from cosim.simulate import ring_positions

    names = ["balloon.z", "payload.z", "tether1.tension", "tether2.tension", "tether3.tension"]
    done, rows = host_run(host, built_fmus["BalloonPlant"], tmp_path, 40, 0.05, {}, names)
    assert done.returncode == 0, done.stderr
    first, last = rows
    rest = static_equilibrium(PlantModel(PlantParams()), ring_positions(3.5))  # the Python library's own search
    assert first["balloon.z"] == pytest.approx(rest.x[2], abs=1e-9)
    assert first["tether1.tension"] == pytest.approx(rest.outputs["tether1.tension"], abs=1e-9)
    assert first["tether1.tension"] == pytest.approx(first["tether2.tension"], abs=1e-9) == first["tether3.tension"]
    assert abs(last["balloon.z"] - first["balloon.z"]) < 1e-9 and abs(last["payload.z"] - first["payload.z"]) < 1e-9


def test_the_c_host_sees_an_invalid_parameter_refused_with_its_reason(host, built_fmus, tmp_path):
    done, _ = host_run(host, built_fmus["BalloonPlant"], tmp_path, 1, 0.05, {"payload.mass": -2.0}, [])
    assert done.returncode == 1
    assert "[host 3 logError] cannot initialise: payload.mass = -2.0: must be a finite number > 0" in done.stderr


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed (.ci/run installs it)")
@pytest.mark.parametrize("name", sorted(MOVING))
def test_valgrind_finds_no_leak_or_invalid_access(host, built_fmus, tmp_path, name):
    """Three cycles of instantiate, initialise (the rest-state search for the plant), 20 steps, terminate, free,
    under memcheck."""
    done, rows = host_run(host, built_fmus[name], tmp_path, 20, 0.05, MOVING[name], [], cycles=3,
                          wrapper=("valgrind", "--error-exitcode=3", "--leak-check=full", "--errors-for-leak-kinds=all",
                                   "-q"))
    assert done.returncode == 0, done.stderr[-3000:]
    assert len(rows) == 2


def test_every_native_fmu_is_covered_here():
    assert set(MOVING) | {"UgvSerialBridge"} == set(NATIVE)


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed (.ci/run installs it)")
def test_the_bridge_in_a_c_host_drives_the_firmware_clean_under_valgrind(host, built_fmus, tmp_path):
    """The C host (no Python, an empty environment, under memcheck) runs UgvSerialBridge.fmu over TCP to the
    firmware's host simulation: 40 steps at ax = 0.05 m/s^2, paced in real time, each command answered; the wheels turned (the
    odometry moved forward); terminate stops the wheels and closes the socket, no leak."""
    from balloon_app.firmware import start_robot, stop_robot

    robot, port = start_robot("firmware", "tcp", 60.0)
    try:
        done, rows = host_run(host, built_fmus["UgvSerialBridge"], tmp_path, 40, 0.05,
                              {"port": f"s:{port}", "reply_timeout": 2.0, "ax": 0.05}, ["x", "vx", "link.round_trip"],
                              paced=True, wrapper=("valgrind", "--error-exitcode=3", "--leak-check=full",
                                       "--errors-for-leak-kinds=all", "-q"))
    finally:
        stop_robot(robot)
    assert done.returncode == 0, done.stderr[-3000:]
    first, last = rows
    assert first["x"] == 0.0 and last["x"] > 0.0 and last["vx"] > 0.0
    assert 0.0 < last["link.round_trip"] < 2.0


def test_fmpy_without_this_project_simulates_the_native_fmus(built_fmus, tmp_path):
    """A fresh virtual environment with only fmpy (and what it needs): no casadi, no numpy of ours, no cosim."""
    environment = tmp_path / "bare"
    venv.EnvBuilder(with_pip=True).create(environment)
    python = environment / "bin" / "python"
    installed = subprocess.run([str(python), "-m", "pip", "install", "--quiet", "fmpy"], capture_output=True, text=True,
                               timeout=600, check=False)
    assert installed.returncode == 0, installed.stderr[-2000:]
    script = (
        "import sys, importlib.util\n"
        "assert importlib.util.find_spec('casadi') is None and importlib.util.find_spec('cosim') is None\n"
        "from fmpy import simulate_fmu\n"
        "u = simulate_fmu(sys.argv[1], stop_time=4.0, step_size=0.05, start_values={'ax': 0.05})\n"
        "p = simulate_fmu(sys.argv[2], stop_time=2.0, step_size=0.05, output_interval=0.05)\n"
        "print(u['x'][-1], u['vx'][-1], p['balloon.z'][0], p['balloon.z'][-1])\n"
    )
    done = subprocess.run([str(python), "-c", script, str(built_fmus["Ugv"]), str(built_fmus["BalloonPlant"])],
                          capture_output=True, text=True, timeout=300, cwd=tmp_path, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    x, vx, z0, z1 = map(float, done.stdout.split())
    assert x == pytest.approx(0.4, abs=1e-12) and vx == pytest.approx(0.2, abs=1e-12)
    assert z0 > 2.0 and abs(z1 - z0) < 1e-9


@pytest.mark.skipif(shutil.which("cmake") is None, reason="cmake is not installed (.ci/run installs it)")
@pytest.mark.parametrize("name", NATIVE)
def test_fmpy_rebuilds_the_binary_from_the_shipped_sources(built_fmus, tmp_path, name):
    """fmpy.build.build_platform_binary (CMake) from sources/buildDescription.xml; the rebuilt FMU gives the
    same results as the one `cosim build` compiled."""
    from fmpy import simulate_fmu
    from fmpy.build import build_platform_binary

    folder = unpacked(built_fmus[name], tmp_path / "unpacked")
    shutil.rmtree(folder / "binaries")
    (tmp_path / "cmake").mkdir()
    build_platform_binary(folder, build_dir=tmp_path / "cmake")
    assert (folder / "binaries" / "linux64" / f"{name}.so").exists()
    if name not in MOVING:  # the bridge: without a robot, what it says before opening the link, and its refusal
        from orchestrator.archives import folder_entries, write_reproducible_zip

        rebuilt = write_reproducible_zip(tmp_path / f"{name}.fmu", folder_entries(folder))
        assert bridge_before_the_link(rebuilt) == bridge_before_the_link(built_fmus[name])
        return
    values = MOVING[name]
    rebuilt = simulate_fmu(str(folder), stop_time=2.0, step_size=0.05, output_interval=0.05, start_values=values)
    original = simulate_fmu(str(built_fmus[name]), stop_time=2.0, step_size=0.05, output_interval=0.05,
                            start_values=values)
    for column in original.dtype.names:
        if column not in WALL_TIME_OUTPUTS:
            assert np.abs(rebuilt[column] - original[column]).max() <= 1e-12, column


def bridge_before_the_link(fmu: Path) -> tuple:
    """UgvSerialBridge's outputs in initialisation mode from a start pose, and its refusal of /dev/null."""
    from orchestrator.errors import FmuCallError
    from orchestrator.fmu import Fmu

    loaded = Fmu(fmu)
    instance = loaded.instantiate("robot")
    instance.set_values({"x0": 1.25, "y0": -0.5, "theta0": 0.3, "port": "/dev/null"})
    instance.setup_experiment(0.0)
    instance.enter_initialization_mode()
    outputs = instance.get_values(["x", "y", "theta", "true_x", "wheel_fl", "link.round_trip"])
    try:
        instance.exit_initialization_mode()
        refusal = "none"
    except FmuCallError as error:
        refusal = str(error).split(": ", 1)[-1]
    instance.free()
    loaded.cleanup()
    return outputs, refusal


@pytest.mark.parametrize("values", [
    {"amplitude": 0.04, "t_coast": 1.0, "ugv2.direction_x": 0.0, "ugv2.direction_y": 1.0},
    {"amplitude": 0.08, "start": 0.5, "t_accel": 1.5, "ugv3.direction_x": -0.6, "ugv3.direction_y": 0.8},
])
def test_the_native_profile_plays_the_rest_to_rest_moves(built_fmus, values):
    """Each robot's output at each communication point is the move's acceleration there (cosim.profiles.
    RestToRestMove, the paper's experiments: +a for t_accel, coast, -a for t_accel), along its direction."""
    from fmpy import simulate_fmu

    from cosim.profiles import RestToRestMove

    result = simulate_fmu(str(built_fmus["Profile"]), stop_time=8.0, step_size=0.05, output_interval=0.05,
                          start_values=values)
    timing = {k: values.get(k, default) for k, default in (("amplitude", 0.05), ("start", 1.0), ("t_accel", 2.0),
                                                           ("t_coast", 0.0))}
    for i in (1, 2, 3):
        direction = (values.get(f"ugv{i}.direction_x", 1.0), values.get(f"ugv{i}.direction_y", 0.0))
        move = RestToRestMove(direction, timing["amplitude"], timing["start"], timing["t_accel"], timing["t_coast"])
        expected = np.array([move.acceleration(t) for t in result["time"]])
        assert np.abs(result[f"ugv{i}.ax"] - expected[:, 0]).max() <= 1e-12
        assert np.abs(result[f"ugv{i}.ay"] - expected[:, 1]).max() <= 1e-12
        assert np.all(result[f"ugv{i}.alpha"] == 0.0)
    assert np.abs(result["ugv1.ax"]).max() == pytest.approx(timing["amplitude"])


def test_the_native_profile_holds_table_accelerations_and_differentiates_table_velocities(built_fmus):
    """A table of accelerations is held from each row to the next; a table of velocities (comments, commas and
    blank lines allowed) is interpolated linearly, so its output is each segment's slope."""
    from fmpy import simulate_fmu

    held = simulate_fmu(str(built_fmus["Profile"]), stop_time=5.0, step_size=0.05, output_interval=0.05,
                        start_values={"mode": "table", "table": "0 0.1 0 0 0 0 0; 2 0 0.2 0 0 0 0; 3.5 -0.1 0 0.05 0.05 0 0"})
    t = held["time"]
    expected_ax = np.where(t < 2.0 - 1e-9, 0.1, np.where(t < 3.5 - 1e-9, 0.0, -0.1))
    assert np.abs(held["ugv1.ax"] - expected_ax).max() == 0.0
    assert np.abs(held["ugv1.ay"] - np.where((t >= 2.0 - 1e-9) & (t < 3.5 - 1e-9), 0.2, 0.0)).max() == 0.0
    assert np.abs(held["ugv2.ax"] - np.where(t >= 3.5 - 1e-9, 0.05, 0.0)).max() == 0.0
    slopes = simulate_fmu(str(built_fmus["Profile"]), stop_time=5.0, step_size=0.05, output_interval=0.05,
                          start_values={"mode": "table", "table.quantity": "velocity",
                                        "table": "0 0 0 0 0 0 0\n1 0.1 0 0 0 0 0\n# c\n3, 0.3, 0.2, 0, 0, 0, 0"})
    t = slopes["time"]
    inside = (t < 1.0 - 1e-9), (t >= 1.0 - 1e-9) & (t < 3.0 - 1e-9), (t >= 3.0 - 1e-9)
    for segment, ax, ay in zip(inside, (0.1, 0.1, 0.0), (0.0, 0.1, 0.0)):
        assert slopes["ugv1.ax"][segment] == pytest.approx(ax, abs=1e-12)
        assert slopes["ugv1.ay"][segment] == pytest.approx(ay, abs=1e-12)


@pytest.mark.parametrize("slip", [0.0, 0.05])
def test_the_native_kinematic_ugv_is_the_double_integrator_of_its_saturated_command(built_fmus, slip):
    """drive kinematic: from rest at (0, 0, 0.3 rad), constant commands within a_max: the robot moves
    (1 - slip) x, v = (1 - slip) a t, its heading theta0 + (1 - slip) alpha t^2 / 2; the wheels turn as commanded;
    a command above a_max is clipped to it."""
    from fmpy import simulate_fmu

    values = {"drive": "kinematic", "ax": 0.08, "ay": -0.05, "alpha": 0.1, "slip": slip, "theta0": 0.3}
    result = simulate_fmu(str(built_fmus["Ugv"]), stop_time=2.0, step_size=0.05, output_interval=0.05,
                          start_values=values)
    t, kept = result["time"], 1.0 - slip
    for name, a in (("x", 0.08), ("y", -0.05)):
        assert np.abs(result[name] - kept * 0.5 * a * t**2).max() <= 1e-12, name
        assert np.abs(result[f"v{name}"] - kept * a * t).max() <= 1e-12, name
    assert np.abs(result["theta"] - (0.3 + kept * 0.05 * t**2)).max() <= 1e-12
    assert np.abs(result["true_x"] - result["x"]).max() == 0.0
    clipped = simulate_fmu(str(built_fmus["Ugv"]), stop_time=1.0, step_size=0.05, output_interval=0.05,
                           start_values={"ax": 5.0})
    assert clipped["applied_ax"][-1] == pytest.approx(UgvParams().a_max, rel=1e-12)


def test_the_native_wheeled_ugv_follows_its_command_with_the_motor_lag_and_slips(built_fmus):
    """drive wheels: the robot's true speed lags the commanded one (motor and PI loops), reaches it within 2 %
    after 2 s of constant acceleration's end, and with slip 0.25 moves 0.75 times as far as its odometry says."""
    from fmpy import simulate_fmu

    held = np.array([(0.0, 0.05), (1.0, 0.05), (1.0, 0.0)], dtype=[("time", float), ("ax", float)])  # a step at 1 s
    runs = {slip: simulate_fmu(str(built_fmus["Ugv"]), stop_time=4.0, step_size=0.05, output_interval=0.05,
                               start_values={"drive": "wheels", "slip": slip}, input=held) for slip in (0.0, 0.25)}
    free, slipping = runs[0.0], runs[0.25]
    t = free["time"]
    assert free["true_vx"][np.argmin(np.abs(t - 0.5))] < 0.025  # lags the command's 0.025 m/s at 0.5 s
    assert free["true_vx"][-1] == pytest.approx(0.05, rel=0.02)  # v = a t_accel, reached
    assert slipping["true_x"][-1] == pytest.approx(0.75 * slipping["x"][-1], rel=1e-3)
    assert slipping["x"][-1] == pytest.approx(free["x"][-1], rel=1e-3)  # odometry sees the wheels, not the ground


@pytest.mark.parametrize("drive", ["kinematic", "wheels"])
def test_a_held_ugv_stops_dead_and_stays_whatever_it_is_commanded(built_fmus, drive):
    """hold true from 1 s: the robot stands where it was at 1 s, every velocity and applied acceleration zero;
    before it, the kinematic robot moved as the double integrator does (x = a t^2 / 2)."""
    from fmpy import simulate_fmu

    held = np.array([(0.0, False), (0.999, False), (1.0, True)], dtype=[("time", float), ("hold", np.bool_)])
    values = {"drive": drive, "ax": 0.08, "ay": -0.05, "x0": 1.0}
    result = simulate_fmu(str(built_fmus["Ugv"]), stop_time=3.0, step_size=0.05, output_interval=0.05,
                          start_values=values, input=held)
    t = result["time"]
    after = t >= 1.05 - 1e-9
    at_stop = np.argmin(np.abs(t - 1.0))
    for name in ("true_x", "true_y", "x", "y"):
        assert np.abs(result[name][after] - result[name][at_stop]).max() <= 1e-12, name
    for name in ("vx", "vy", "true_vx", "true_vy", "applied_ax", "applied_ay"):
        assert np.abs(result[name][after]).max() <= 1e-12, name
    assert np.abs(result["true_vx"][t < 1.0 - 1e-9]).max() > 0.02  # it moved before
    if drive == "kinematic":
        assert result["x"][at_stop] == pytest.approx(1.0 + 0.5 * 0.08 * 1.0**2, abs=1e-12)


#: Shared libraries a native FMU may need at run time: the C library and libm, nothing else.
SYSTEM_LIBRARIES = {"libc.so.6", "libm.so.6"}


@pytest.mark.skipif(shutil.which("nm") is None or shutil.which("readelf") is None, reason="binutils is not installed")
@pytest.mark.parametrize("name", NATIVE)
def test_a_native_binary_needs_only_the_c_library_and_libm(built_fmus, tmp_path, name):
    """`nm -D --undefined-only`: every undefined symbol is versioned by glibc (GLIBC_*: libc or libm), and the
    binary names no other library (readelf's NEEDED): no Python, no CasADi, no libstdc++."""
    library = unpacked(built_fmus[name], tmp_path) / "binaries" / "linux64" / f"{name}.so"
    symbols = subprocess.run(["nm", "-D", "--undefined-only", str(library)], capture_output=True, text=True,
                             check=True).stdout.split("\n")
    undefined = [line.split()[-1] for line in symbols if line.strip()]
    foreign = [s for s in undefined if "@GLIBC_" not in s and not s.startswith(("__gmon_start__", "_ITM_", "__cxa_finalize"))]
    assert undefined and not foreign, foreign
    dynamic = subprocess.run(["readelf", "-d", str(library)], capture_output=True, text=True, check=True).stdout
    needed = set(re.findall(r"\(NEEDED\)\s+Shared library: \[([^\]]+)\]", dynamic))
    assert needed <= SYSTEM_LIBRARIES, needed


@pytest.fixture(scope="module")
def bare_python(tmp_path_factory) -> Path:
    """The Python of a fresh virtual environment with libcosimpy and nothing of this project."""
    environment = tmp_path_factory.mktemp("bare") / "venv"
    venv.EnvBuilder(with_pip=True).create(environment)
    python = environment / "bin" / "python"
    installed = subprocess.run([str(python), "-m", "pip", "install", "--quiet", "libcosimpy"], capture_output=True,
                               text=True, timeout=900, check=False)
    assert installed.returncode == 0, installed.stderr[-2000:]
    return python


#: A libcosim run of an .ssp (argv[1]) for argv[2] seconds at 0.05 s, printing "RESULT component.variable=value ..."
#: of the argv[3:] after the last step; it first checks that nothing of this project can be imported.
LIBCOSIM_RUN = (
    "import sys, importlib.util\n"
    "assert all(importlib.util.find_spec(m) is None for m in ('fmpy', 'casadi', 'cosim', 'orchestrator'))\n"
    "from libcosimpy.CosimExecution import CosimExecution\n"
    "from libcosimpy.CosimObserver import CosimObserver\n"
    "execution = CosimExecution.from_ssp_file(sys.argv[1], step_size=int(0.05e9))\n"
    "observer = CosimObserver.create_last_value()\n"
    "execution.add_observer(observer)\n"
    "index = {i.name.decode(): i.index for i in execution.slave_infos()}\n"
    "refs = {n: {v.name.decode(): v.reference for v in execution.slave_variables(index[n])} for n in index}\n"
    "execution.simulate_until(int(round(float(sys.argv[2]) * 1e9)))\n"
    "values = [observer.last_real_values(index[c], [refs[c][v]])[0] for c, v in (a.split('.', 1) for a in sys.argv[3:])]\n"
    "print('RESULT', *(f'{a}={v!r}' for a, v in zip(sys.argv[3:], values)))\n"
)


def libcosim_values(python: Path, archive: Path, stop: float, probes: list[str], cwd: Path) -> dict[str, float]:
    """LIBCOSIM_RUN in ``python`` (an environment without this project): the probes' values at ``stop`` [s]."""
    done = subprocess.run([str(python), "-c", LIBCOSIM_RUN, str(archive), repr(stop), *probes], capture_output=True,
                          text=True, timeout=600, cwd=cwd, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    result = [line for line in done.stdout.splitlines() if line.startswith("RESULT ")][-1]  # libcosim logs to stdout
    return {k: float(v) for k, v in (pair.split("=") for pair in result.split()[1:])}


def test_bare_libcosim_runs_the_papers_whole_closed_loop(tmp_path, built_fmus, bare_python):
    """libcosim with nothing of this project (no fmpy, casadi, cosim: every FMU native, the MPC too) runs the
    paper's closed loop packed as an .ssp: the payload ends within 3 cm of the last waypoint (1, -1, 0.1 m), and
    where `cosim run` puts it (within 1e-6 m: the same FMUs under another master)."""
    from balloon_app.library import SCENARIO_SOURCES
    from orchestrator.results import read_results
    from orchestrator.run import RunOptions, run

    archive = pack_source(SCENARIO_SOURCES / "paper_closed_loop.toml", built_fmus["Ugv"].parent, tmp_path / "paper.ssp")
    probes = [f"plant.payload.{axis}" for axis in "xyz"]
    theirs = libcosim_values(bare_python, archive, 40.0, probes, tmp_path)
    assert np.hypot(np.hypot(theirs["plant.payload.x"] - 1.0, theirs["plant.payload.y"] + 1.0),
                    theirs["plant.payload.z"] - 0.1) < 0.03, theirs
    assert run(archive, RunOptions(out=tmp_path / "run")).status == "completed"
    ours = read_results(tmp_path / "run")
    for probe in probes:
        assert abs(float(ours[probe][-1]) - theirs[probe]) < 1e-6, (probe, float(ours[probe][-1]), theirs[probe])


def test_bare_libcosim_runs_the_native_robots_at_rest(tmp_path, built_fmus, bare_python):
    """libcosim in a fresh virtual environment with libcosimpy and nothing of this project (no fmpy, no casadi, no
    cosim) runs robots_at_rest packed as an .ssp (BalloonPlant and three Ugv, all native): the payload stays at its
    rest state (within 1e-9 m over 2 s) and the robots where the formation put them."""
    from balloon_app.library import SCENARIO_SOURCES

    archive = pack_source(SCENARIO_SOURCES / "robots_at_rest.toml", built_fmus["Ugv"].parent, tmp_path / "rest.ssp")
    probes = ["plant.payload.z", "plant.balloon.z", "ugv2.x"]
    payload0, balloon0, ugv2_x0 = (libcosim_values(bare_python, archive, 0.05, probes, tmp_path)[p] for p in probes)
    payload1, balloon1, ugv2_x1 = (libcosim_values(bare_python, archive, 2.0, probes, tmp_path)[p] for p in probes)
    assert balloon0 > 2.0 and abs(balloon1 - balloon0) < 1e-9 and abs(payload1 - payload0) < 1e-9
    assert ugv2_x0 == pytest.approx(3.95 * np.cos(2 * np.pi / 3), abs=1e-9) and ugv2_x1 == ugv2_x0


#: Parameters that may take any real value (every other Real or Integer parameter of a shipped FMU declares its
#: range, which the FMU enforces): positions, headings, directions, means and heights, each checked otherwise.
ANY_REAL = {
    "BalloonPlant": {"tether.azimuth_offset"},
    "Mpc": {"tether.azimuth_offset", "mpc.payload_min_z", "mpc.payload_max_z",  # their order: MpcSettings
            "mpc.horizon", "mpc.substeps", "mpc.max_iterations"},  # integers >= 1: MpcSettings
    "Profile": {f"ugv{i}.direction_{a}" for i in (1, 2, 3) for a in "xy"},  # a unit vector or 0, 0: profile.c
    "Ugv": {"x0", "y0", "theta0"},
    "UgvSerialBridge": {"x0", "y0", "theta0"},
    "Wind": {"mean_x", "mean_y", "mean_z"},
}


@pytest.mark.parametrize("name", sorted(ANY_REAL))
def test_every_number_parameter_declares_its_range_unless_any_real_is_allowed(built_fmus, name):
    """A parameter with a physical range and no declared min/max went unchecked: Ugv.fmu took slip = 1 (no motion
    at all) and BalloonPlant.fmu integrator.max_substep = NaN without a word."""
    free = {v.name for v in read_model_description(str(built_fmus[name])).modelVariables
            if v.causality == "parameter" and v.type in ("Real", "Integer") and v.min is None and v.max is None}
    assert free == ANY_REAL[name]


@pytest.mark.parametrize("name, values, named", [
    ("Ugv", {"slip": 1.0}, "slip"), ("Ugv", {"slip": -0.1}, "slip"),
    ("BalloonPlant", {"integrator.max_substep": 0.0}, "integrator.max_substep"),
    ("BalloonPlant", {"integrator.max_substep": float("nan")}, "integrator.max_substep"),
    ("BalloonPlant", {"integrator.expected_step": -1.0}, "integrator.expected_step"),
])
def test_a_native_fmu_refuses_a_parameter_outside_its_declared_range(built_fmus, name, values, named):
    from orchestrator.errors import FmuCallError
    from orchestrator.fmu import Fmu

    fmu = Fmu(built_fmus[name])
    instance = fmu.instantiate("checked")
    try:
        instance.set_values(values)
        instance.setup_experiment(0.0)
        instance.enter_initialization_mode()
        with pytest.raises(FmuCallError, match=named.replace(".", r"\.")):
            instance.exit_initialization_mode()
    finally:
        instance.free()
        fmu.cleanup()

