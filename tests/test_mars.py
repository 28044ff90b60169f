"""Mars: the preset's envelope floats the payload there, and the paper's tracking task works on Mars."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cosim.equilibrium import EquilibriumSolver
from cosim.errors import ParameterError
from cosim.parameters import MARS, BalloonParams, PlantParams, mars_plant, net_buoyancy
from cosim.plant import PlantModel
from cosim.simulate import ring_positions


def test_the_paper_balloon_cannot_fly_on_mars_and_the_preset_can():
    with pytest.raises(ParameterError, match="cannot lift its own structure in 'mars'"):
        PlantParams(environment=MARS, balloon=BalloonParams())
    plant = mars_plant()
    lift = net_buoyancy(plant.balloon, plant.environment)
    payload_weight = plant.payload.mass * MARS.g
    # by hand: CO2-rich air of 43.34 g/mol and helium at 636 Pa and 210 K, ideal gases (0.01579 and 0.001458 kg/m^3),
    # (rho_a - rho_He) * pi/6 * 10^3 m^3 * 3.711 m/s^2 - 1390 kg/m^3 * 12e-6 m * pi * 100 m^2 * 3.711 m/s^2
    rho_air, rho_he = 636 * 0.04334 / (8.314462618 * 210), 636 * 0.004002602 / (8.314462618 * 210)
    assert MARS.rho_air == pytest.approx(0.01579, abs=1e-5) and MARS.rho_gas == pytest.approx(rho_he, rel=1e-12)
    assert lift == pytest.approx((rho_air - rho_he) * np.pi / 6 * 1000 * 3.711 - 1390 * 12e-6 * np.pi * 100 * 3.711, rel=1e-9)
    assert lift > payload_weight + 3 * 1.0  # the tethers keep more than 1 N each


def test_on_mars_the_payload_hangs_free_at_the_scenarios_start():
    eq = EquilibriumSolver(PlantModel(mars_plant())).solve(ring_positions(10.0))
    assert eq.outputs["ground.normal_force"] == 0.0 and eq.outputs["payload.z"] == pytest.approx(1.08, abs=0.01)
    tensions = [eq.outputs[f"tether{i}.tension"] for i in (1, 2, 3)]
    assert min(tensions) > 1.0 and np.ptp(tensions) < 1e-6  # symmetric ring, equal tensions


def test_mars_tracking_scenario(built_fmus, tmp_path):
    from balloon_app.build import pack_source
    from orchestrator.results import read_results
    from orchestrator.run import RunOptions, run

    source = Path(__file__).resolve().parent.parent / "balloon_app" / "scenarios" / "mars_tracking.toml"
    archive = pack_source(source, built_fmus["BalloonPlant"].parent, tmp_path / "mars.ssp")
    result = run(archive, RunOptions(out=tmp_path / "run"))
    assert result.status == "completed", result.error
    d = read_results(tmp_path / "run")
    settled = d["time"] >= 30.0
    error = np.sqrt(sum((d[f"plant.payload.{a}"] - d[f"mpc.ref.{a}"]) ** 2 for a in "xyz"))
    assert error[settled].max() < 0.03
    assert min(d[f"plant.tether{i}.tension"].min() for i in (1, 2, 3)) > 0.0
    assert set(d["mpc.status"]) == {0.0}
