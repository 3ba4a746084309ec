"""bench/slew_floor.py: the whole-path estimate is counted over the same window samples as the summary."""

from __future__ import annotations

import numpy as np
import pytest

from bench.band_goals import goal_pose
from bench.slew_floor import run_with_slew_floor
from solvers.resolvers.qp import QpParameters
from solvers.simulation import Scenario


@pytest.fixture(scope="module")
def goal_scenario(paper_model):
    """bench/band_goals.py's goal 1 at h = 0.1 s: one whose states force joints into the band."""
    base = Scenario(control_period=0.1)
    offset = np.random.default_rng(1).uniform(-0.5, 0.5, paper_model.dof)
    return base.with_changes(target_pose=goal_pose(paper_model, base, offset))


def test_unbounded_reach_is_the_pointwise_floor(paper_model, goal_scenario):
    """With a reach past the whole grid each sample takes its own best z, so the estimate is the
    run's low_speed_fraction_floor (same window samples, same denominator), and it is not zero."""
    result, least = run_with_slew_floor(paper_model, goal_scenario, QpParameters(max_acceleration=1e3))
    floor = result.summary["low_speed_fraction_floor"]
    assert floor > 0.0
    assert least == pytest.approx(floor, abs=1e-12)


def test_bounded_reach_is_not_below_the_pointwise_floor(paper_model, goal_scenario):
    """On one run's states a bounded slew can only cost more than each sample's own best z."""
    result, least = run_with_slew_floor(paper_model, goal_scenario, QpParameters())
    assert least >= result.summary["low_speed_fraction_floor"] > 0.0


def test_an_unbounded_qp_has_no_slew_floor(paper_model, goal_scenario):
    with pytest.raises(ValueError, match="max_acceleration"):
        run_with_slew_floor(paper_model, goal_scenario, QpParameters(max_acceleration=None))
