"""The ``interval`` sign policy: never an empty interval when a non-empty one exists, continuity,
bounded slew, and every answer verified against the task and the floors."""

from __future__ import annotations

import numpy as np
import pytest

from solvers.band import line_intervals
from solvers.linalg import minimum_norm_solution
from solvers.resolvers import Status, resolve
from solvers.resolvers.qp import QpParameters, QpResolver
from solvers.resolvers.qp.intervals import choose_interval

V_S = 3.5e-3


def _state(rng, speed):
    jacobian = rng.normal(size=(6, 7))
    twist = rng.normal(size=6) * speed
    dq_now = rng.normal(size=7) * speed
    return jacobian, twist, dq_now


@pytest.mark.parametrize("seed", range(5))
def test_chosen_interval_is_a_non_empty_band_free_interval(seed):
    """Over random states: whenever a band-free interval exists the choice is one of them, its
    signs make the floors feasible (the hard stage), and the answer is ok with every joint clear."""
    rng = np.random.default_rng(seed)
    parameters = QpParameters(sign_policy="interval", dq_max=0.05)
    resolver = QpResolver(parameters)
    feasible = 0
    for _ in range(60):
        jacobian, twist, dq_now = _state(rng, rng.choice([1e-3, 5e-3, 2e-2]))
        pinv, particular = minimum_norm_solution(jacobian, twist)
        band = line_intervals(pinv.null_vector, particular, V_S * (1 + parameters.margin), parameters.dq_max)
        choice = choose_interval(pinv.null_vector.tolist(), particular.tolist(), dq_now.tolist(), V_S, parameters, None)
        result = resolve(resolver, jacobian, twist, dq_now, V_S)
        if result.details.stage != "relaxed":  # relaxed: dq_max cannot hold with the task (degraded)
            assert np.linalg.norm(jacobian @ result.dq - twist) <= 1e-8
        else:
            assert result.status is Status.DEGRADED
        assert np.all(np.abs(result.dq) <= parameters.dq_max * (1 + 1e-6))
        if not band.feasible:
            assert choice is None
            continue
        feasible += 1
        assert (choice.lo, choice.hi) in band.intervals and choice.lo <= choice.hi
        assert choice.inside  # no period given: no slew, straight into the interval
        assert result.status is Status.OK, result.diagnostics.notes
        assert np.all(np.abs(result.dq) >= V_S * (1 + parameters.margin) * (1 - 1e-6))
        assert result.details.verified is True
    assert 0 < feasible < 60  # both kinds of state occur


def test_stays_in_the_interval_holding_theta_dot_now():
    """No switch without need: when theta_dot_now's z lies in an interval, that one is chosen,
    even when another interval holds the minimum-norm point."""
    rng = np.random.default_rng(11)
    parameters = QpParameters(sign_policy="interval", dq_max=0.1)
    checked = 0
    for _ in range(200):
        jacobian, twist, _ = _state(rng, 5e-3)
        pinv, particular = minimum_norm_solution(jacobian, twist)
        normal = pinv.null_vector
        band = line_intervals(normal, particular, V_S * 1.01, 0.1)
        if len(band.intervals) < 2:
            continue
        lo, hi = band.intervals[-1]
        z = 0.5 * (lo + hi)
        dq_now = particular + z * normal
        choice = choose_interval(normal.tolist(), particular.tolist(), dq_now.tolist(), V_S, parameters, None)
        assert (choice.lo, choice.hi) == (lo, hi)
        checked += 1
    assert checked > 20


def test_slew_is_bounded_by_max_acceleration_times_period():
    rng = np.random.default_rng(4)
    parameters = QpParameters(sign_policy="interval", dq_max=0.1, max_acceleration=0.05)
    resolver = QpResolver(parameters)
    slews = 0
    for _ in range(200):
        jacobian, twist, dq_now = _state(rng, 1e-2)
        pinv, particular = minimum_norm_solution(jacobian, twist)
        result = resolve(resolver, jacobian, twist, dq_now, V_S, period=0.1)
        if result.details.stage == "relaxed":
            continue
        assert np.linalg.norm(jacobian @ result.dq - twist) <= 1e-8
        step = float(pinv.null_vector @ (result.dq - dq_now))
        assert abs(step) <= 0.05 * 0.1 * (1 + 1e-9)
        if result.details.stage == "slack" and result.details.solver_status == "interval":
            slews += 1
            assert result.status is Status.DEGRADED  # in the band while moving: said so
    assert slews > 0
