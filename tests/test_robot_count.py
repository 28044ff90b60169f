"""n robots (3 to 12): the FMUs built per robot count, the MPC sharing the load of more than three tethers as
the elastic plant does, and the shipped four- and six-robot scenarios carrying the payload."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from cosim.equilibrium import EquilibriumSolver
from cosim.mpc.controller import MpcController, MpcSettings
from cosim.parameters import PlantParams, TetherParams, UgvParams
from cosim.plant import PlantModel
from cosim.simulate import ring_positions
from fmus.build import FMU_NAMES
from fmus.variants import PER_ROBOT_COUNT, built_robot_count, variant_folder

SCENARIOS = Path(__file__).resolve().parent.parent / "balloon_app" / "scenarios"
#: The shipped scenario for each robot count beyond the paper's three.
SHIPPED = {4: "paper_four_robots", 6: "paper_six_robots"}


@pytest.mark.parametrize("robots", [2, 13])
def test_a_robot_count_outside_3_to_12_is_refused_in_one_line(tmp_path, robots):
    for command in (["balloon_app", "build"], ["fmus.build"]):
        completed = subprocess.run([sys.executable, "-m", *command, "--out", str(tmp_path / "out"), "--robots",
                                    str(robots)], capture_output=True, text=True, timeout=120)
        assert completed.returncode != 0
        assert "Traceback" not in completed.stderr and str(robots) in completed.stderr
        assert "3, 4, 5" in completed.stderr and "12" in completed.stderr
        assert not (tmp_path / "out" / "fmus").exists() or not any((tmp_path / "out" / "fmus").iterdir())


@pytest.mark.parametrize("robots", [3, 5, 12])
def test_the_fmus_for_n_robots_name_every_robot_and_record_their_count(fmus_for_robots, robots):
    """Built with the count as a build parameter: the same model identifiers and file names for every count, the
    count recorded in the model description (read back without looking at the name), every robot's variables
    and no other robot's; the count-independent FMUs record none."""
    fmus = fmus_for_robots(robots)
    expected = {f"ugv{i}" for i in range(1, robots + 1)}
    for name in FMU_NAMES:
        md = read_model_description(str(fmus[name]))
        assert md.coSimulation.modelIdentifier == name and fmus[name].name == f"{name}.fmu"
        assert built_robot_count(fmus[name]) == (robots if name in PER_ROBOT_COUNT else None), name
        if name not in PER_ROBOT_COUNT:
            continue
        assert fmus[name].parent == variant_folder(fmus["Ugv"].parent, robots)
        named = {v.name.split(".")[0] for v in md.modelVariables if v.name.startswith("ugv")}
        assert named == expected, name
        outputs = {v.name for v in md.modelVariables if v.causality == "output"}
        if name != "BalloonPlant":
            assert {f"ugv{i}.{a}" for i in range(1, robots + 1) for a in ("ax", "ay", "alpha")} <= outputs
        else:
            assert {f"tether{i}.tension" for i in range(1, robots + 1)} <= outputs
            assert f"tether{robots + 1}.tension" not in outputs


def test_fmpy_validates_a_model_description_with_the_build_record(fmus_for_robots):
    """The VendorAnnotations entry sits where FMI 2.0's schema puts it: fmpy's schema validation passes."""
    for name in PER_ROBOT_COUNT:
        read_model_description(str(fmus_for_robots(5)[name]), validate=True)


@pytest.mark.parametrize("robots", [4, 5, 6])
def test_a_profile_table_for_n_robots_drives_every_robot(fmus_for_robots, robots):
    """The native Profile.fmu reads rows of 1 + 2n numbers: robot i gets the i-th pair (here i and -i / 10)."""
    from fmpy import simulate_fmu

    row = " ".join(f"{i / 100} {-i / 1000}" for i in range(1, robots + 1))
    path = fmus_for_robots(robots)["Profile"]
    result = simulate_fmu(str(path), stop_time=1.0, output_interval=0.5,
                          start_values={"mode": "table", "table": f"0 {row}"})
    for i in range(1, robots + 1):
        assert result[f"ugv{i}.ax"][-1] == pytest.approx(i / 100, abs=1e-12)
        assert result[f"ugv{i}.ay"][-1] == pytest.approx(-i / 1000, abs=1e-12)


def irregular_formation(robots: int) -> np.ndarray:
    """Robots on a 3.5 m ring, every other one 1 mm further out and the first turned 10 deg off its place: no
    symmetry, so the stiff tethers share the load unevenly (a few millimetres more slacken some)."""
    ring = ring_positions(3.5, robots)
    radii = 3.5 + 0.001 * (np.arange(robots) % 2)
    angles = np.arctan2(ring[:, 1], ring[:, 0]) + np.radians(10.0) * (np.arange(robots) == 0)
    return np.column_stack([radii * np.cos(angles), radii * np.sin(angles)])


@pytest.mark.parametrize("robots", [4, 5, 6])
def test_more_than_three_tethers_share_the_load_as_the_elastic_plant_does(robots):
    """The MPC's first tensions at a rest state of the elastic plant are the plant's own tensions there (found
    by its static equilibrium, not by the MPC), within 2 %: the model shares a statically indeterminate load
    by the tethers' stiffness, as the plant does."""
    xy = irregular_formation(robots)
    plant = PlantParams(tethers=TetherParams(model="elastic", count=robots))
    rest = EquilibriumSolver(PlantModel(plant)).solve(xy)
    tensions = np.array([rest.outputs[f"tether{i}.tension"] for i in range(1, robots + 1)])
    assert tensions.max() > 1.3 * tensions.min()  # an uneven share: the test can tell
    controller = MpcController(PlantParams(tethers=TetherParams(model="rigid", count=robots)), UgvParams(),
                               MpcSettings(disturbance_gain=0.0))
    o = rest.outputs
    ugv = np.zeros((robots, 6))
    ugv[:, 0:2] = xy
    x0 = controller.model.layout.assemble([o["balloon.x"], o["balloon.y"], o["balloon.z"]],
                                          [o["balloon.phi"], o["balloon.theta"], o["balloon.psi"]],
                                          [o["payload.phi"], o["payload.theta"]], np.zeros(3), np.zeros(3), np.zeros(2),
                                          ugv)
    payload = np.array([o["payload.x"], o["payload.y"], o["payload.z"]])
    result = controller.solve(x0, np.tile(payload, (controller.settings.horizon, 1)), payload_position=payload)
    assert result.status == 0, result.message
    np.testing.assert_allclose(controller.previous_tensions, tensions, rtol=0.02)


def assert_flies_the_paper_task(d: dict, robots: int) -> None:
    """Within 1.5 cm of the reference at 30-40 s (the paper's 3 cm) and of the last waypoint at the end, every
    tether taut, every solve a solution, every robot within a_max, no tether beyond the robot count."""
    t = d["time"]
    error = np.sqrt(sum((d[f"plant.payload.{a}"] - d[f"mpc.ref.{a}"]) ** 2 for a in "xyz"))
    assert error[(t >= 30.0) & (t <= 40.0)].max() < 0.015
    assert np.linalg.norm([d["plant.payload.x"][-1] - 1.0, d["plant.payload.y"][-1] + 1.0]) < 0.015
    assert min(d[f"plant.tether{i}.tension"].min() for i in range(1, robots + 1)) > 0.5
    assert f"plant.tether{robots + 1}.tension" not in d
    assert set(d["mpc.status"]) == {0.0}
    a_max = UgvParams().a_max
    assert max(np.abs(d[f"ugv{i}.applied_a{a}"]).max() for i in range(1, robots + 1) for a in "xy") <= a_max + 1e-12


@pytest.mark.parametrize("robots, kind", [(4, "ltv"), (4, "nmpc"), (6, "ltv")])
def test_n_robots_carry_the_payload_through_the_paper_waypoints(fmus_for_robots, tmp_path, robots, kind):
    """The shipped scenario flies the paper's task (7.6 mm measured at 30-40 s for four, 8.0 for six)."""
    from balloon_app.build import pack_source
    from orchestrator.results import read_results
    from orchestrator.run import RunOptions, run

    fmus = fmus_for_robots(robots)
    archive = pack_source(SCENARIOS / f"{SHIPPED[robots]}.toml", fmus["Ugv"].parent, tmp_path / "n.ssp")
    result = run(archive, RunOptions(out=tmp_path / "run", overrides={"mpc.controller.kind": kind}))
    assert result.status == "completed", result.error
    assert_flies_the_paper_task(read_results(tmp_path / "run"), robots)


def scenario_without_its_build(built_fmus, tmp_path, robots: int):
    """(FMU folder, scenario, environment): a build folder holding the default FMUs only, and a three-line scenario
    (paper_six_robots with counts.robots = ``robots``) whose FMUs it lacks, for `cosim run` in a subprocess."""
    import os
    import shutil

    fmu_dir = tmp_path / "build" / "fmus"
    fmu_dir.mkdir(parents=True)
    for path in built_fmus.values():
        shutil.copy(path, fmu_dir)
    source = tmp_path / f"robots{robots}.toml"
    source.write_text(f'extends = "paper_six_robots"\nname = "robots{robots}"\ncounts = {{ robots = {robots} }}\n')
    return fmu_dir, source, {**os.environ, "COSIM_BUILD_DIR": str(tmp_path / "build")}


def test_two_runs_of_an_eight_robot_scenario_build_its_fmus_once_and_fly_the_paper_task(built_fmus, tmp_path):
    """A three-line scenario (paper_six_robots with counts.robots = 8) in a build folder that has no FMUs for
    eight: two `cosim run`s started together build them once (the second waits for the first's build), and both
    fly the paper's task (10.4 mm measured at 30-40 s), with a clean verdict."""

    from orchestrator.results import read_results

    fmu_dir, source, env = scenario_without_its_build(built_fmus, tmp_path, 8)
    runs = [subprocess.Popen([sys.executable, "-m", "balloon_app", "run", str(source), "--out", str(tmp_path / f"run{k}")],
                             env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for k in (1, 2)]
    errors = [run.communicate(timeout=1200)[1] for run in runs]
    assert [run.returncode for run in runs] == [0, 0], errors
    assert sum(e.count("building BalloonPlant, Mpc, Profile for 8 robots") for e in errors) == 1, errors
    assert all("Traceback" not in e for e in errors)
    for k in (1, 2):
        assert_flies_the_paper_task(read_results(tmp_path / f"run{k}"), 8)
    assert {built_robot_count(fmu_dir / "robots-8" / f"{n}.fmu") for n in PER_ROBOT_COUNT} == {8}


def test_twelve_robots_fly_the_paper_task(built_fmus, tmp_path):
    """paper_six_robots with counts.robots = 12 (11.1 mm measured at 30-40 s): the FMUs for twelve are built when
    the scenario loads."""
    from balloon_app.library import model_library
    from orchestrator.results import read_results
    from orchestrator.run import RunOptions, run

    from .support import build_folder

    source = tmp_path / "twelve.toml"
    source.write_text('extends = "paper_six_robots"\nname = "twelve"\ncounts = { robots = 12 }\n')
    library = model_library(build_folder(built_fmus, tmp_path))
    result = run(source, RunOptions(out=tmp_path / "run", library=library))
    assert result.status == "completed", result.error
    assert_flies_the_paper_task(read_results(tmp_path / "run"), 12)


def test_the_pictures_of_a_six_robot_run_draw_six_robots_and_their_tethers(fmus_for_robots, tmp_path):
    """The animation's scene has six robots, and six tether anchors 60 deg apart about the balloon's centre at the
    elevation the plant uses; the figures are written."""
    from balloon_app.animation import load_scene
    from balloon_app.build import pack_source
    from balloon_app.figures import plot_results
    from orchestrator.run import RunOptions, run

    fmus = fmus_for_robots(6)
    archive = pack_source(SCENARIOS / "paper_six_robots.toml", fmus["Ugv"].parent, tmp_path / "n.ssp")
    assert run(archive, RunOptions(out=tmp_path / "run", stop_time=1.0)).status == "completed"
    scene = load_scene(tmp_path / "run")
    assert scene.robots.shape[1:] == (6, 3) and scene.anchors.shape[1:] == (6, 3) and scene.tensions.shape[1] == 6
    offsets = scene.anchors[0] - scene.balloon[0, 0:3]
    azimuths = np.degrees(np.unwrap(np.arctan2(offsets[:, 1], offsets[:, 0])))
    np.testing.assert_allclose(np.diff(azimuths), 60.0, atol=0.5)  # the balloon barely turns in 1 s
    elevation = TetherParams().attach_elevation
    np.testing.assert_allclose(offsets[:, 2] / np.linalg.norm(offsets, axis=1), np.sin(elevation), atol=1e-3)
    written = plot_results(tmp_path / "run")
    assert written and all(Path(p).stat().st_size > 0 for p in written)


@pytest.mark.parametrize("robots", [2, 13, "six"])
def test_a_scenario_robot_count_no_build_makes_is_refused_in_one_line(tmp_path, robots):
    source = tmp_path / "bad.toml"
    source.write_text(f'extends = "paper_six_robots"\ncounts = {{ robots = {robots!r} }}\n'.replace("'", '"'))
    completed = subprocess.run([sys.executable, "-m", "balloon_app", "run", str(source), "--out", str(tmp_path / "run")],
                               capture_output=True, text=True, timeout=300)
    assert completed.returncode == 2, completed.stderr
    lines = [line for line in completed.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in completed.stderr, completed.stderr
    assert "robots" in lines[0] and str(robots) in lines[0]
    assert not (tmp_path / "run").exists()


def test_a_refused_start_of_eight_robots_names_every_robot(fmus_for_robots):
    """A 5 m/s wind at the start of the default 3.5 m ring of eight robots leaves no taut rest state: the refusal
    lists all eight positions (it listed the first three, whatever the count)."""
    from orchestrator.errors import FmuCallError
    from orchestrator.fmu import Fmu

    fmu = Fmu(fmus_for_robots(8)["BalloonPlant"])
    instance = fmu.instantiate("plant")
    instance.set_values({"wind.vx": 5.0})
    instance.setup_experiment(0.0)
    instance.enter_initialization_mode()
    with pytest.raises(FmuCallError) as refusal:
        instance.exit_initialization_mode()
    instance.free()
    message = str(refusal.value)
    assert "no taut static equilibrium found for UGVs at" in message
    listed = message.split("no taut static equilibrium found for UGVs at ")[1]
    assert listed.count("[") == 1 + 8 and "[2.475, -2.475]] m" in listed  # ugv8 at -45 deg on the 3.5 m ring


def test_a_ctrl_c_during_an_on_demand_build_exits_130_and_leaves_no_half_built_fmu(built_fmus, tmp_path):
    """A terminal's Ctrl-C reaches the whole process group, the build's process too: the run ends interrupted
    (exit 130, one line saying so), not as a failed build (it was exit 2 with the build's traceback), and the
    count's folder holds no FMU and no scratch folder."""
    import os
    import signal
    import time

    fmu_dir, source, env = scenario_without_its_build(built_fmus, tmp_path, 7)
    run = subprocess.Popen([sys.executable, "-m", "balloon_app", "run", str(source), "--out", str(tmp_path / "run")],
                           env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                           preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    seen = [run.stderr.readline() for _ in range(1)]
    assert "building BalloonPlant, Mpc, Profile for 7 robots" in seen[0], seen
    time.sleep(2.0)  # the build is under way (it takes tens of seconds)
    os.killpg(run.pid, signal.SIGINT)
    _, rest = run.communicate(timeout=300)
    lines = [line for line in rest.splitlines() if line.strip() and not line.startswith("SIGINT: ")]
    assert run.returncode == 130, rest
    assert len(lines) == 1 and "interrupted by SIGINT while building" in lines[0] and "Traceback" not in rest, rest
    assert sorted(p.name for p in (fmu_dir / "robots-7").iterdir()) == [".build-lock"]


def test_cosim_build_rebuilds_every_count_built_before_in_its_folder(fmus_for_robots, tmp_path):
    """A count built on demand (or with --robots) stays in the FMU folder; after the code changes, `cosim build`
    must rebuild it too, or Mpc.fmu refuses to run beside the new library (seen: bench/robot_count.py on a stale
    robots-12). The counts come from what each FMU records, whatever its folder is called."""
    import shutil

    from balloon_app.build import robot_counts_built

    fmu_dir = tmp_path / "fmus"
    for robots, folder in ((4, "robots-4"), (6, "renamed")):
        (fmu_dir / folder).mkdir(parents=True)
        shutil.copy(fmus_for_robots(robots)["Mpc"], fmu_dir / folder / "Mpc.fmu")
    (fmu_dir / "empty").mkdir()
    assert robot_counts_built(fmu_dir) == {4, 6}
