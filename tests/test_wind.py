"""The wind: Wind.fmu's gust statistics against the Gauss-Markov process's closed form, seeding,
saved state, and Wind.fmu pushing the balloon downwind in co-simulation."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.errors import ParameterError
from cosim.wind import WindParams


def gusts(built_fmus, stop: float, step: float, **values) -> np.ndarray:
    """Wind.fmu's wind.vx/vy/vz at every communication point of ``step`` [s] up to ``stop`` [s], (K, 3)."""
    from fmpy import simulate_fmu

    result = simulate_fmu(str(built_fmus["Wind"]), stop_time=stop, step_size=step, output_interval=step,
                          start_values=values)
    return np.column_stack([result[f"wind.v{a}"] for a in "xyz"])


def test_gust_statistics_match_the_first_order_process(built_fmus):
    """Stationary std sigma (vertical: ratio * sigma) and autocorrelation exp(-s / tau).

    200 000 samples at dt = 0.25 s with tau = 2 s: about 25 000 correlation times, so the
    sample std is within ~1 % and the lag-tau autocorrelation within ~0.02 of exp(-1)."""
    samples = gusts(built_fmus, 50_000.0, 0.25, mean_x=1.0, intensity=0.4, vertical_ratio=0.5, time_constant=2.0,
                    seed=3)
    assert samples.mean(axis=0) == pytest.approx([1.0, 0.0, 0.0], abs=0.02)
    assert samples.std(axis=0) == pytest.approx([0.4, 0.4, 0.2], rel=0.03)
    gust = samples[:, 0] - samples[:, 0].mean()
    lag = 8  # tau / dt
    correlation = np.dot(gust[:-lag], gust[lag:]) / np.dot(gust, gust)
    assert correlation == pytest.approx(np.exp(-1.0), abs=0.03)


def test_the_same_seed_gives_the_same_gusts_and_another_seed_others(built_fmus):
    a, b = (gusts(built_fmus, 1.0, 0.05, intensity=0.2, seed=5) for _ in range(2))
    c = gusts(built_fmus, 1.0, 0.05, intensity=0.2, seed=6)
    assert np.array_equal(a, b) and not np.allclose(a, c)


def test_saved_state_continues_identically(built_fmus):
    """fmi2GetFMUstate after 10 steps, 5 steps on, fmi2SetFMUstate: the same 5 winds again, to the bit."""
    from orchestrator.fmu import Fmu

    fmu = Fmu(built_fmus["Wind"])
    instance = fmu.instantiate("wind")
    names = [f"wind.v{a}" for a in "xyz"]
    instance.set_values({"intensity": 0.3, "seed": 2})
    instance.setup_experiment(0.0)
    instance.enter_initialization_mode()
    instance.exit_initialization_mode()
    for k in range(10):
        instance.do_step(0.1 * k, 0.1)
    saved = instance.get_state()

    def five_steps() -> list[list[float]]:
        winds = []
        for k in range(10, 15):
            instance.do_step(0.1 * k, 0.1)
            winds.append(list(instance.get_values(names).values()))
        return winds

    ahead = five_steps()
    instance.set_state(saved)
    again = five_steps()
    instance.free_state(saved)
    instance.terminate()
    instance.free()
    fmu.cleanup()
    assert np.array_equal(ahead, again) and not np.allclose(ahead[0], ahead[-1])


def test_no_intensity_is_the_steady_wind(built_fmus):
    assert np.array_equal(gusts(built_fmus, 1.0, 0.5, mean_x=0.5, mean_z=-0.1),
                          np.tile([0.5, 0.0, -0.1], (3, 1)))


def test_bad_wind_parameters_are_named_together():
    with pytest.raises(ParameterError) as caught:
        WindParams(intensity=-1.0, time_constant=0.0, seed=-2)
    text = str(caught.value)
    assert "intensity = -1.0" in text and "time_constant = 0.0" in text and "seed = -2" in text


def test_wind_fmu_pushes_the_balloon_downwind(built_fmus, tmp_path):
    """Plant, three UGVs standing still and Wind.fmu with a steady 0.5 m/s along +y: the balloon and the payload
    rest downwind, towards +y, and with the wind reversed by the same amount towards -y."""
    from orchestrator.results import read_results
    from orchestrator.run import RunOptions, run

    fmus = built_fmus["BalloonPlant"].parent
    body = f'''
name = "wind_drift"
base_step = 0.05
stop_time = 8.0
fmu_dir = "{fmus}"
connections = [
  "wind.wind.vx -> plant.wind.vx", "wind.wind.vy -> plant.wind.vy", "wind.wind.vz -> plant.wind.vz",
  "ugv1.x -> plant.ugv1.x", "ugv1.y -> plant.ugv1.y",
  "ugv2.x -> plant.ugv2.x", "ugv2.y -> plant.ugv2.y",
  "ugv3.x -> plant.ugv3.x", "ugv3.y -> plant.ugv3.y",
]
[components.plant]
fmu = "BalloonPlant.fmu"
[components.ugv1]
fmu = "Ugv.fmu"
parameters = {{ x0 = 3.5, y0 = 0.0 }}
[components.ugv2]
fmu = "Ugv.fmu"
parameters = {{ x0 = -1.75, y0 = 3.0311 }}
[components.ugv3]
fmu = "Ugv.fmu"
parameters = {{ x0 = -1.75, y0 = -3.0311 }}
[components.wind]
fmu = "Wind.fmu"
parameters = {{ mean_y = MEAN }}
'''
    drift = {}
    for mean in (0.5, -0.5):
        scenario = tmp_path / f"wind_{mean}.toml"
        scenario.write_text(body.replace("MEAN", str(mean)))
        result = run(scenario, RunOptions(out=tmp_path / f"run_{mean}"))
        assert result.status == "completed", result.error
        d = read_results(tmp_path / f"run_{mean}")
        assert d["wind.wind.vy"][-1] == mean
        # the robots' ring is centred on the origin, where the balloon rests in calm air (by symmetry): the start
        # is the rest state in the start wind (Wind.fmu gives it in initialisation mode), held to the end
        drift[mean] = (d["plant.balloon.y"][-1], d["plant.payload.y"][-1])
        assert d["plant.balloon.y"][0] == pytest.approx(d["plant.balloon.y"][-1], abs=1e-6)
    assert drift[0.5][0] > 0.01 and drift[0.5][1] > 0.0
    assert drift[-0.5][0] == pytest.approx(-drift[0.5][0], rel=0.05)  # mirror symmetry of the formation


def test_shipped_wind_scenario_runs_with_wind_into_plant_and_mpc(built_fmus, tmp_path):
    """scenarios/paper_wind.toml as shipped: the run completes, the MPC always solves, the wind it
    reads is the plant's, and the steady part holds the payload within 0.1 m of its goal at 30-40 s."""
    from pathlib import Path

    from balloon_app.build import pack_source
    from orchestrator.results import read_results
    from orchestrator.run import RunOptions, run

    source = Path(__file__).resolve().parent.parent / "balloon_app" / "scenarios" / "paper_wind.toml"
    archive = pack_source(source, built_fmus["BalloonPlant"].parent, tmp_path / "wind.ssp")
    result = run(archive, RunOptions(out=tmp_path / "run", overrides={"wind.intensity": 0.0}))
    assert result.status == "completed", result.error
    d = read_results(tmp_path / "run")
    assert set(d["mpc.status"]) == {0.0} and np.all(d["wind.wind.vy"] == 0.3)
    settled = d["time"] >= 30.0
    error = np.sqrt(sum((d[f"plant.payload.{a}"] - d[f"mpc.ref.{a}"]) ** 2 for a in "xyz"))
    assert error[settled].max() < 0.1


def test_paper_wind_starts_at_rest_in_its_wind(built_fmus, tmp_path):
    """Wind.fmu gives its start wind in initialisation mode, so the plant's rest-state search sees it: the balloon
    starts displaced downwind (+y, where paper_wind's 0.3 m/s blows) and at rest, and the MPC's first disturbance
    estimate, the trim that makes that state a rest state of its model under the measured wind, is about zero
    (from the calm-air rest state it was -0.05 N: the wrong sign)."""
    from pathlib import Path

    from balloon_app.build import pack_source
    from orchestrator.results import read_results
    from orchestrator.run import RunOptions, run

    source = Path(__file__).resolve().parent.parent / "balloon_app" / "scenarios" / "paper_wind.toml"
    archive = pack_source(source, built_fmus["BalloonPlant"].parent, tmp_path / "wind.ssp")
    result = run(archive, RunOptions(out=tmp_path / "run", stop_time=2.0, overrides={"wind.intensity": 0.0}))
    assert result.status == "completed", result.error
    d = read_results(tmp_path / "run")
    assert d["plant.balloon.y"][0] > 0.005 and abs(d["plant.balloon.x"][0]) < 1e-3
    # at rest: unbalanced, the wind's 0.09 N of drag on about 8 kg would give 0.5 mm/s within the first step
    assert abs(d["plant.balloon.vy"][0]) < 1e-9 and abs(d["plant.balloon.vy"][1]) < 1e-4
    assert abs(d["mpc.estimate.balloon.fy"][1]) < 0.01
