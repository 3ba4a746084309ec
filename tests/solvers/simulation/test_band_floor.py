"""The band-free floor in the simulation summary: a lower bound no resolver beats."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from solvers.band import band_free
from solvers.robot import JointLimits
from solvers.resolvers import make_resolver
from solvers.resolvers.qp import QpParameters
from solvers.simulation import Scenario, simulate

#: rad/s: above the paper path's peak pinv speed (0.088 rad/s), so the task fits within it.
LIMIT = 0.1


@pytest.fixture(scope="module")
def limited_runs(paper_model):
    # every command within the speed limit (the joint limits' velocities, tightened to LIMIT), and
    # the band-free floor computed with the same limit
    limits = dataclasses.replace(paper_model.limits, velocity=(LIMIT,) * paper_model.dof)
    scenario = Scenario()
    return {name: simulate(paper_model, scenario, make_resolver(name, parameters), limits=limits)
            for name, parameters in (("pinv", None), ("qp", QpParameters()))}


def test_no_resolver_beats_the_floor(limited_runs):
    for name, result in limited_runs.items():
        summary = result.summary
        assert max(summary["peak_dq"]) <= LIMIT * (1 + 1e-9), name  # it respected the limit
        assert summary["low_speed_fraction"] >= summary["low_speed_fraction_floor"], name
        assert 0.0 <= summary["low_speed_fraction_floor"] <= summary["band_free_infeasible_fraction"] <= 1.0


def test_floor_samples_agree_with_the_single_state_check(limited_runs, paper_model):
    """At sampled states of the run, forced_in_band equals band_free() on that step's task."""
    result = limited_runs["pinv"]
    s = result.series
    for k in range(20, len(s["t"]) - 20, 17):
        q = paper_model.configuration(s["q"][k], s["base_position"][k], s["base_orientation"][k])
        jacobian = paper_model.kinematics(q).generalized_jacobian
        twist = jacobian @ s["dq"][k]  # pinv meets the task exactly: this is the commanded twist
        expected = band_free(jacobian, twist, result.scenario.stribeck_velocity * (1 - 1e-6), LIMIT).fewest_in_band
        assert s["forced_in_band"][k] == expected, k


def test_without_a_speed_limit_the_paper_path_is_band_free(paper_model):
    """No limit: far enough along ker J every joint is fast, so a band-free answer always exists."""
    unlimited = simulate(paper_model, Scenario(), make_resolver("pinv"), limits=JointLimits.unlimited(paper_model.dof))
    summary = unlimited.summary
    assert summary["band_free_infeasible_fraction"] == 0.0
    assert summary["low_speed_fraction"] > 0.1  # pinv still crawls: the floor is not the resolver's result
    assert np.all(unlimited.series["forced_in_band"] == 0)


def test_with_the_paper_arms_limits_the_window_is_band_free_but_not_the_start(default_runs):
    """At 10 deg/s a band-free theta_dot exists at every window sample of the paper path; at rest
    before t1 (x_dot ~ 0) one joint the null space barely moves would need more than its limit."""
    result = default_runs["pinv"]
    assert result.summary["band_free_infeasible_fraction"] == 0.0
    forced, t = result.series["forced_in_band"], result.series["t"]
    assert np.any(forced[t < result.scenario.window[0]] > 0)
