"""The optimisation window's ramp: no velocity step at t1 and t2."""

from __future__ import annotations

import numpy as np
import pytest

from solvers.resolvers import make_resolver
from solvers.resolvers.qp import QpParameters
from solvers.simulation import Scenario, simulate
from solvers.stepping import window_weights


def test_window_weights_are_one_in_the_window_and_smooth_outside():
    t = np.linspace(0.0, 10.0, 10001)
    weights = window_weights(t, (3.0, 7.0), 1.0, 1e-3)
    assert np.all(weights[(t >= 3.0) & (t <= 7.0)] == 1.0)
    assert np.all(weights[(t <= 2.0) | (t >= 8.0)] == 0.0)
    assert np.all((weights >= 0.0) & (weights <= 1.0))
    # smoothstep: the largest change per sample is 1.5 h / blend (the slope at mid-ramp)
    assert np.abs(np.diff(weights)).max() <= 1.5 * 1e-3 / 1.0 * (1 + 1e-6)


def _steps_at_window_edges(result):
    s, (t1, t2) = result.series, result.scenario.window
    h = result.scenario.control_period
    steps = np.abs(np.diff(s["dq"], axis=0)).max(axis=1)
    k1, k2 = int(round(t1 / h)), int(round(t2 / h))
    around = np.r_[k1 - int(1.5 / h):k1 + 2, k2 - 1:k2 + int(1.5 / h)]
    return steps[around].max()


@pytest.mark.parametrize("period", [0.1, 0.01])
def test_ramp_removes_the_step_at_t1_and_t2(paper_model, period):
    scenario = Scenario(control_period=period)
    threshold = scenario.velocity_jump_threshold
    band_free = QpParameters(max_acceleration=None)  # interval signs, switched at t1, t2
    switched = simulate(paper_model, scenario.with_changes(window_blend=0.0), make_resolver("qp", band_free))
    ramped = simulate(paper_model, scenario, make_resolver("qp"))  # the default: 2 s ramps, slew at 0.05 rad/s^2
    assert _steps_at_window_edges(switched) > threshold  # the switch is a step (the test can fail)
    assert _steps_at_window_edges(ramped) <= threshold
    # the ramp leaves the task to the resolver's answers: both ends meet it
    assert np.all(ramped.series["task_residual"] <= 1e-8)
