"""bench/bench_kinematics.py: its Python reference path runs the same simulation (to rounding) and
leaves the product path in place afterwards."""

import numpy as np

from bench.bench_kinematics import python_reference_path
from solvers.model import FreeFloatingModel
from solvers.resolvers import make_resolver
from solvers.simulation import Scenario, runner, simulate
from solvers.simulation.plants.kinematic import KinematicPlant


def test_the_reference_path_runs_the_same_simulation_and_is_undone():
    model = FreeFloatingModel()
    scenario = Scenario(duration=4.0, window=(1.0, 3.0))
    compiled = simulate(model, scenario, make_resolver("qp"))
    product = (runner._kinematics, KinematicPlant.sample, KinematicPlant.advance)
    with python_reference_path(model):
        assert model.step_kinematics(model.configuration(scenario.q0))[0].shape == (3,)
        assert runner._kinematics is not product[0]
        reference = simulate(model, scenario, make_resolver("qp"))
    assert (runner._kinematics, KinematicPlant.sample, KinematicPlant.advance) == product
    assert "step_kinematics" not in vars(model)
    assert np.array_equal(compiled.series["status"], reference.series["status"])
    assert np.abs(compiled.series["dq_cmd"] - reference.series["dq_cmd"]).max() < 1e-12
    assert compiled.summary["velocity_jumps"] == reference.summary["velocity_jumps"]
