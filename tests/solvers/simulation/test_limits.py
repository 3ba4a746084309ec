"""The simulator under the robot's joint limits: every command within them, the time spent at a
limit and whether the goal was reached reported honestly."""

import math
import tomllib

import numpy as np
import pytest

from solvers.model import FreeFloatingModel
from solvers.resolvers import make_resolver
from solvers.robot import ROBOTS_DIR, robot_from_dict
from solvers.simulation import Scenario, simulate


def _paper_arm_with(**link_limits) -> FreeFloatingModel:
    """The paper arm with some links' limits replaced: ``link_limits`` maps a joint index to a table."""
    data = tomllib.loads((ROBOTS_DIR / "paper_arm.toml").read_text())
    for index, table in link_limits.items():
        data["links"][int(index.removeprefix("j"))]["limits"] = table
    data["name"] = "limited_arm"
    return FreeFloatingModel(robot_from_dict(data))


def test_the_paper_run_is_untouched_by_the_default_limits(default_runs, paper_model):
    for result in default_runs.values():
        summary = result.summary
        assert summary["goal_reached"] is True
        assert summary["limit_time_s"] == [0.0] * 7 and not result.series["limited"].any()
        assert np.all(result.series["limit_scale"] == 1.0)
        assert np.abs(result.series["dq"]).max() < paper_model.limits.velocity[0]
        assert summary["statuses"]["failed"] == 0


@pytest.mark.parametrize("resolver", ["pinv", "gpm", "qp"])
def test_a_slow_joint_limits_every_command_and_the_time_is_reported(resolver):
    slow = math.radians(2.0)  # joint 5: the paper run needs ~4-8 deg/s there
    model = _paper_arm_with(j5={"velocity": slow})
    scenario = Scenario()
    result = simulate(model, scenario, make_resolver(resolver))
    dq, limited = result.series["dq"], result.series["limited"]
    assert np.abs(dq[:, 5]).max() <= slow * (1 + 1e-12)
    summary = result.summary
    assert summary["limit_time_s"] == pytest.approx(list(limited.sum(axis=0) * scenario.control_period))
    assert summary["limit_time_s"][5] > 0.0
    assert summary["statuses"]["degraded"] >= limited.any(axis=1).sum()
    assert set(result.series["status"][limited.any(axis=1)]) <= {"degraded", "failed"}
    assert summary["goal_reached"] == (summary["final_position_error"] <= scenario.goal_position_tolerance
                                       and summary["final_orientation_error"] <= scenario.goal_orientation_tolerance)


def test_the_position_task_reaches_its_goal_whatever_the_orientation(paper_model):
    """3-D task: only the position counts (the orientation is left free by design)."""
    scenario = Scenario(task="position", duration=4.0, window=(1.0, 3.0), target_pose=(7.6, 5.2, 7.3, 0.0, 0.0, 0.0))
    summary = simulate(paper_model, scenario, make_resolver("pinv")).summary
    assert summary["final_orientation_error"] > scenario.goal_orientation_tolerance
    assert summary["final_position_error"] <= scenario.goal_position_tolerance and summary["goal_reached"] is True


@pytest.mark.parametrize("resolver", ["pinv", "qp"])
def test_a_joint_stops_at_its_position_limit(resolver):
    """Joint 5 rises from 170 deg to ~240 deg in the paper run; an upper limit at 190 deg holds it."""
    upper = math.radians(190.0)
    model = _paper_arm_with(j5={"position_lower": -5.0, "position_upper": upper, "velocity": 0.17453292519943295})
    result = simulate(model, Scenario(), make_resolver(resolver))
    q = result.series["q"][:, 5]
    assert q.max() <= upper and q.max() > upper - math.radians(1.0)  # reaches it, never crosses
    assert result.summary["limit_time_s"][5] > 0.0
    assert result.summary["goal_reached"] is False  # the path needs joint 5 beyond its limit


def test_goal_tolerances_are_validated():
    from solvers.simulation import ScenarioError

    with pytest.raises(ScenarioError, match="goal_position_tolerance"):
        Scenario(goal_position_tolerance=0.0)
    with pytest.raises(ScenarioError, match="position_limit_gain"):
        Scenario(position_limit_gain=1.5)
