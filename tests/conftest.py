import numpy as np
import pytest

from solvers.model import FreeFloatingModel

PAPER_Q0 = np.deg2rad([-50.0, -170.0, 150.0, -60.0, 130.0, 170.0, 0.0])


@pytest.fixture(scope="session")
def paper_model() -> FreeFloatingModel:
    return FreeFloatingModel()


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261212)
