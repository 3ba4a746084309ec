import pytest

from solvers.resolvers import make_resolver
from solvers.simulation import Scenario, simulate


@pytest.fixture(scope="session")
def default_runs(paper_model):
    """The paper's default scenario (40 s at 10 Hz, 401 samples) with pinv and gpm, run once."""
    return {name: simulate(paper_model, Scenario(), make_resolver(name)) for name in ("pinv", "gpm")}
