"""Shared fixtures: models are built once per test session (building takes ~0.2 s)."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.equilibrium import EquilibriumSolver
from cosim.parameters import PlantParams, TetherParams
from cosim.plant import PlantModel
from cosim.simulate import ring_positions

from .support import HANGING_RADIUS


@pytest.fixture(scope="session")
def elastic_params() -> PlantParams:
    return PlantParams()


@pytest.fixture(scope="session")
def rigid_params() -> PlantParams:
    return PlantParams(tethers=TetherParams(model="rigid"))


@pytest.fixture(scope="session")
def elastic_model(elastic_params) -> PlantModel:
    return PlantModel(elastic_params)


@pytest.fixture(scope="session")
def rigid_model(rigid_params) -> PlantModel:
    return PlantModel(rigid_params)


@pytest.fixture(scope="session")
def hanging_ring() -> np.ndarray:
    return ring_positions(HANGING_RADIUS)


@pytest.fixture(scope="session")
def elastic_solver(elastic_model) -> EquilibriumSolver:
    return EquilibriumSolver(elastic_model)


@pytest.fixture(scope="session")
def rigid_solver(rigid_model) -> EquilibriumSolver:
    return EquilibriumSolver(rigid_model)
