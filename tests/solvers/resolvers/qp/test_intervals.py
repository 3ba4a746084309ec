"""The ``interval`` sign policy: never an empty interval when a non-empty one exists, continuity,
bounded slew, per-joint (asymmetric) bounds, every answer verified against the task and the
floors, and the compiled twin ``_native.choose_interval`` equal to the reference."""

from __future__ import annotations

import numpy as np
import pytest

import math

from solvers import _native
from solvers.band import line_intervals
from solvers.limits import JointLimits, velocity_bounds
from solvers.linalg import minimum_norm_solution
from solvers.resolvers import Status, resolve
from solvers.resolvers.qp import QpParameters, QpResolver
from solvers.resolvers.qp.intervals import choose_interval

from .cases import speed_box

V_S = 3.5e-3


def _state(rng, speed):
    jacobian = rng.normal(size=(6, 7))
    twist = rng.normal(size=6) * speed
    dq_now = rng.normal(size=7) * speed
    return jacobian, twist, dq_now


def _reference(normal, particular, dq_now, parameters, lower, upper, reach=math.inf):
    n = len(normal)
    lower = [lower] * n if np.isscalar(lower) else list(lower)
    upper = [upper] * n if np.isscalar(upper) else list(upper)
    return choose_interval(list(map(float, normal)), list(map(float, particular)), list(map(float, dq_now)),
                           lower, upper, V_S, V_S * (1 + parameters.margin), parameters.continuity_weight, reach)


@pytest.mark.parametrize("seed", range(5))
def test_chosen_interval_is_a_non_empty_band_free_interval(seed):
    """Over random states: whenever a band-free interval exists the choice is one of them, its
    signs make the floors feasible (the hard stage), and the answer is ok with every joint clear."""
    rng = np.random.default_rng(seed)
    parameters = QpParameters(sign_policy="interval", margin=0.01)
    resolver = QpResolver(parameters)
    feasible = 0
    for _ in range(60):
        jacobian, twist, dq_now = _state(rng, rng.choice([1e-3, 5e-3, 2e-2]))
        pinv, particular = minimum_norm_solution(jacobian, twist)
        band = line_intervals(pinv.null_vector, particular, V_S * (1 + parameters.margin), 0.05)
        choice = _reference(pinv.null_vector, particular, dq_now, parameters, -0.05, 0.05)
        result = resolve(resolver, jacobian, twist, dq_now, V_S, bounds=speed_box(7, 0.05))
        if result.diagnostics.limit_scale == 1.0:
            assert np.linalg.norm(jacobian @ result.dq - twist) <= 1e-8
        else:  # the speed limit cannot hold with the task: followed more slowly, degraded
            assert result.status is Status.DEGRADED
        assert np.all(np.abs(result.dq) <= 0.05 * (1 + 1e-6))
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
    parameters = QpParameters(sign_policy="interval", margin=0.01)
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
        choice = _reference(normal, particular, dq_now, parameters, -0.1, 0.1)
        assert (choice.lo, choice.hi) == (lo, hi)
        checked += 1
    assert checked > 20


def test_slew_is_bounded_by_max_acceleration_times_period():
    rng = np.random.default_rng(4)
    parameters = QpParameters(sign_policy="interval", margin=0.01, max_acceleration=0.05)
    resolver = QpResolver(parameters)
    slews = 0
    for _ in range(200):
        jacobian, twist, dq_now = _state(rng, 1e-2)
        pinv, particular = minimum_norm_solution(jacobian, twist)
        result = resolve(resolver, jacobian, twist, dq_now, V_S, period=0.1, bounds=speed_box(7, 0.1))
        if result.diagnostics.limit_scale < 1.0:  # the speed limit cannot hold with the task
            continue
        assert np.linalg.norm(jacobian @ result.dq - twist) <= 1e-8
        step = float(pinv.null_vector @ (result.dq - dq_now))
        assert abs(step) <= 0.05 * 0.1 * (1 + 1e-9)
        if result.details.stage == "slack" and result.details.solver_status == "interval":
            slews += 1
            assert result.status is Status.DEGRADED  # in the band while moving: said so
    assert slews > 0


@pytest.mark.parametrize("seed", range(4))
def test_compiled_twin_equals_the_reference(seed):
    """_native.choose_interval gives the reference's choice on random states, asymmetric bounds
    (some one-sided: a joint near a position limit) and slew bounds."""
    rng = np.random.default_rng(100 + seed)
    parameters = QpParameters(sign_policy="interval")
    compared = infeasible = 0
    for _ in range(150):
        jacobian, twist, dq_now = _state(rng, rng.choice([1e-3, 5e-3, 2e-2]))
        pinv, particular = minimum_norm_solution(jacobian, twist)
        upper = rng.uniform(0.01, 0.08, 7)
        lower = -rng.uniform(0.01, 0.08, 7)
        near_stop = rng.random(7) < 0.2  # a joint near a stop: its box is one-sided
        upper = np.where(near_stop & (rng.random(7) < 0.5), rng.uniform(-0.02, 0.0, 7), upper)
        lower = np.where(near_stop & (upper > 0), rng.uniform(0.0, 0.005, 7), lower)
        reach = float(rng.choice([math.inf, 1e-3, 5e-3]))
        reference = _reference(pinv.null_vector, particular, dq_now, parameters, lower, upper, reach)
        twin = _native.choose_interval(pinv.null_vector, particular, dq_now, lower, upper, V_S,
                                       V_S * (1 + parameters.margin), parameters.continuity_weight, reach)
        if reference is None:
            assert twin is None
            infeasible += 1
            continue
        lo, hi, signs, z_now, z, inside, count = twin
        assert (lo, hi, signs, inside, count) == (reference.lo, reference.hi, reference.signs, reference.inside,
                                                  reference.count)
        assert z_now == pytest.approx(reference.z_now, rel=1e-12, abs=1e-15)
        assert z == pytest.approx(reference.z, rel=1e-12, abs=1e-15)
        compared += 1
    assert compared > 10 and infeasible > 5


def test_per_joint_bounds_are_respected():
    """With a joint-limit box (joint 2 close to its upper position stop, so its upper bound is
    small), every answer of the interval policy is within the box, and every ok one clear of the
    band."""
    rng = np.random.default_rng(7)
    resolver = QpResolver(QpParameters(sign_policy="interval", margin=0.01, max_acceleration=None))
    inf = (math.inf,) * 7
    limits = JointLimits((-1.0,) * 7, (1.0,) * 7, (0.05,) * 7, inf, inf)
    q = np.zeros(7)
    q[2] = 1.0 - 0.002  # upper bound = gain (q_max - q) / h = 0.01 rad/s at h = 0.1 s, gain 0.5
    bounds = velocity_bounds(limits, q, 0.1, 0.5)
    assert 0.0 < bounds.upper[2] < 0.05
    ok = 0
    for _ in range(80):
        jacobian, twist, dq_now = _state(rng, 5e-3)
        result = resolve(resolver, jacobian, twist, dq_now, V_S, period=0.1, bounds=bounds)
        assert np.all(result.dq >= bounds.lower - 1e-12) and np.all(result.dq <= bounds.upper + 1e-12)
        if result.status is Status.OK:
            ok += 1
            assert result.details.solver_status == "interval"
            assert np.all(np.abs(result.dq) >= V_S * 1.01 * (1 - 1e-6))
            assert np.linalg.norm(jacobian @ result.dq - twist) <= 1e-8
    assert ok > 10
