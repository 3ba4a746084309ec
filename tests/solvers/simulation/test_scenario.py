"""Scenario defaults (paper section 4) and validation that names the offending field."""

import numpy as np
import pytest

from solvers.resolvers import make_resolver
from solvers.robot import paper_arm, robot_from_dict
from solvers.simulation import MAX_STEPS, FrictionParameters, Scenario, ScenarioError, simulate


def test_defaults_are_the_papers_section_4():
    s = Scenario()
    assert (s.duration, s.control_period, s.window) == (40.0, 0.1, (3.0, 37.0))
    assert np.allclose(np.rad2deg(s.q0), [-50, -170, 150, -60, 130, 170, 0])
    assert s.target_pose == (9.5, 0.0, 3.0, 0.0, -0.5, -2.0)
    assert np.rad2deg(s.stribeck_velocity) == pytest.approx(0.2)
    assert s.steps == 400 and s.friction_substeps == 100
    assert s.friction == FrictionParameters() and s.friction.sigma0 == 1e5


@pytest.mark.parametrize("changes,field", [
    ({"control_period": 0.3}, "control_period"),
    ({"control_period": 0.0}, "control_period"),
    ({"duration": -1.0}, "duration"),
    ({"duration": float("inf")}, "duration"),
    ({"duration": 1000.0, "control_period": 1e-3}, "control_period"),
    ({"duration": 1e-5, "control_period": 1e-6}, "control_period"),
    ({"target_pose": (1e5, 0, 0, 0, 0, 0)}, "target_pose"),
    ({"base_position": (0, -2e4, 0)}, "base_position"),
    ({"window": (5.0, 2.0)}, "window"),
    ({"window": (3.0,)}, "window"),
    ({"q0": (0.0, float("nan"))}, "q0"),
    ({"q0": "abc"}, "q0"),
    ({"base_orientation": (0, 0, 0, 0)}, "base_orientation"),
    ({"target_pose": (1, 2, 3, 4, 5)}, "target_pose"),
    ({"orientation_convention": "euler"}, "orientation_convention"),
    ({"task": "orientation"}, "task"),
    ({"clik_gain": 30.0}, "clik_gain"),
    ({"clik_gain": -1.0}, "clik_gain"),
    ({"stribeck_velocity": 0.0}, "stribeck_velocity"),
    ({"stribeck_velocity": 1e-9}, "stribeck_velocity"),
    ({"friction": {"coulomb": 1e-320, "stiction": 1e-320}}, "friction.coulomb"),
    ({"friction": {"sigma0": 1e300}}, "friction.sigma0"),
    ({"seed": -1}, "seed"),
    ({"seed": 1.5}, "seed"),
    ({"friction_substep": 1e-7}, "friction_substep"),
    ({"friction": {"sigma0": -1.0}}, "friction.sigma0"),
    ({"friction": {"mode": "coulomb"}}, "friction.mode"),
    ({"friction": {"stiction": 0.5}}, "friction.stiction"),
    ({"friction": {"no_such": 1}}, "friction"),
    ({"no_such_field": 1}, "no_such_field"),
])
def test_invalid_values_raise_scenario_error_naming_the_field(changes, field):
    with pytest.raises(ScenarioError) as info:
        Scenario().with_changes(**changes) if "no_such_field" not in changes else Scenario.from_dict(changes)
    assert info.value.field == field
    assert str(info.value).startswith(f"{field}: ")
    assert isinstance(info.value, ValueError)


def test_run_size_is_bounded():
    Scenario(duration=MAX_STEPS * 1e-3, control_period=1e-3)  # exactly at the bound: fine
    with pytest.raises(ScenarioError, match="exceeds the limit"):
        Scenario(duration=MAX_STEPS * 1e-3 + 1e-3, control_period=1e-3)


def test_one_kilohertz_divides_forty_seconds():
    s = Scenario(control_period=1e-3)
    assert s.steps == 40_000 and s.friction_substeps == 1


def test_dict_round_trip():
    s = Scenario(task="position", friction=FrictionParameters(mode="paper", sigma2=0.1), seed=3)
    data = s.to_dict()
    assert data["friction"]["mode"] == "paper" and isinstance(data["q0"], list)
    assert Scenario.from_dict(data) == s


def test_joint_count_is_checked_against_the_model(paper_model):
    with pytest.raises(ScenarioError) as info:
        simulate(paper_model, Scenario(q0=(0.0, 0.0, 0.0)), make_resolver("pinv"))
    assert info.value.field == "q0"


def test_the_window_keeps_its_place_when_only_the_duration_changes():
    """[3, 37] s of 40 s is 7.5 % to 92.5 % of the run: the same share for any duration, whether
    the scenario is built, changed, or read from a dict (the CLI's --scenario file)."""
    assert Scenario(duration=20.0).window == (1.5, 18.5)
    assert Scenario().with_changes(duration=20.0).window == (1.5, 18.5)
    assert Scenario.from_dict({"duration": 4.0}).window == pytest.approx((0.3, 3.7))
    custom = Scenario(duration=10.0, window=(2.0, 4.0))
    assert custom.with_changes(duration=20.0).window == (4.0, 8.0)  # a chosen window scales too
    # a window given with the duration is taken as it is
    assert Scenario().with_changes(duration=20.0, window=(0.0, 20.0)).window == (0.0, 20.0)
    assert Scenario().with_changes(control_period=0.05).window == (3.0, 37.0)


def test_a_bad_duration_is_named_before_the_window_is_scaled():
    with pytest.raises(ScenarioError, match="^duration"):
        Scenario().with_changes(duration="long")
    with pytest.raises(ScenarioError, match="^duration"):
        Scenario(duration=float("nan"))
