"""The embedded simulator: the paper's 40 s manoeuvre with any resolver, LuGre friction and torques.

    from solvers.model import FreeFloatingModel
    from solvers.resolvers import make_resolver
    from solvers.simulation import Scenario, simulate, compare

    model = FreeFloatingModel()                      # build once, reuse
    result = simulate(model, Scenario(), make_resolver("gpm"))
    result.summary["low_speed_fraction"], result.series["tau"]

Modules: :mod:`.scenario` (what to run, validated), :mod:`.trajectory` (path and CLIK),
:mod:`.dynamics` (torques, eq. 7), :mod:`.metrics` (summary), :mod:`.runner` (the loop). Numerics
only: the figures (:mod:`service.plots`) and the ``stribeck simulate|compare`` commands
(:mod:`service.simulation_cli`) belong to the application layer.
"""

from ..friction import FrictionParameters
from .metrics import METRIC_NAMES
from .result import SimulationResult
from .runner import SimulationCancelled, compare, simulate
from .scenario import MAX_STEPS, Scenario, ScenarioError

__all__ = [
    "FrictionParameters", "MAX_STEPS", "METRIC_NAMES", "Scenario", "ScenarioError", "SimulationCancelled",
    "SimulationResult", "compare", "simulate",
]
