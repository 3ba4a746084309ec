"""Joint limits and the safety layer (solvers/limits.py, resolve()'s bounds, the QP's limit bounds).

The physical claims checked here: no answer of any status leaves the limits' velocity box; ``ok``
means no limit acted; a scaled answer keeps the direction of the unscaled one (J theta_dot is the
twist times limit_scale, exactly the path followed more slowly); the QP keeps the task exact
whenever the task is feasible within the box (decided independently here, by intersecting the
intervals of the one-dimensional null-space line); a state outside the position limits is never
solved from.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from schemas.common import JOINT_ANGLE_LIMIT, JOINT_RATE_LIMIT, TWIST_LIMIT
from solvers.limits import feasible_task_scale, scale_into, velocity_bounds
from solvers.resolvers import Status, make_resolver, resolve
from solvers.resolvers.qp import QpParameters
from solvers.resolvers.qp.backends import BACKENDS

BACKEND_NAMES = tuple(BACKENDS)  # the installed ones
from solvers.robot import JointLimits, LimitLooseningError, RobotDescriptionError
from tests.conftest import PAPER_Q0, VS, shared_paper_model

#: rounding allowed on a bound, rad/s (the layer clips, so answers are on the bound to ~1e-16)
EXACT = 1e-12
RESOLVERS = [("pinv", None), ("gpm", None)] + [("qp", QpParameters(backend=b)) for b in BACKEND_NAMES]


def _paper_limits():
    return shared_paper_model().limits


def test_bounds_are_the_velocity_form_of_the_position_limits():
    limits = JointLimits((-1.0, -2.0, -math.inf), (1.0, 2.0, math.inf), (0.5, 10.0, 0.3), (math.inf,) * 3,
                         (math.inf,) * 3)
    q = np.array([0.9, -1.5, 100.0])
    bounds = velocity_bounds(limits, q, control_period=0.1, gain=0.5)
    # joint 0: upper 0.5 (1 - 0.9) / 0.1 = 0.5 ... equal to v_max; lower 0.5 (-1.9) / 0.1 = -9.5 -> -0.5
    assert bounds.upper[0] == pytest.approx(0.5) and bounds.lower[0] == -0.5
    # joint 1: lower 0.5 (-2 + 1.5) / 0.1 = -2.5 (position), upper min(10, 0.5 * 3.5 / 0.1 = 17.5) = 10
    assert bounds.lower[1] == pytest.approx(-2.5) and bounds.upper[1] == 10.0
    assert bounds.describe([1, 2]) == "joint 1 (lower position limit), joint 2 (velocity limit 0.3 rad/s)"
    assert (bounds.lower[2], bounds.upper[2]) == (-0.3, 0.3)  # no position limit: the speed limit only
    assert bounds.outside == ()


def test_a_joint_approaching_its_limit_never_crosses_it():
    """Applying the upper bound each period closes the fraction ``gain`` of the gap: q -> q_max from below."""
    limits = JointLimits((-1.0,), (1.0,), (math.inf,), (math.inf,), (math.inf,))
    q, h = 0.0, 0.1
    for _ in range(200):
        q += h * velocity_bounds(limits, [q], h, 0.5).upper[0]
        assert q <= 1.0
    assert q == pytest.approx(1.0, abs=1e-12)


def test_state_outside_the_position_limits_is_named():
    q = np.array(PAPER_Q0)
    q[3] = 100.0
    bounds = velocity_bounds(_paper_limits(), q)
    assert bounds.outside == (3,)
    assert "joint 3" in bounds.outside_note() and "100" in bounds.outside_note()


@settings(max_examples=200, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), log_speed=st.floats(-6, 3))
def test_scaling_is_the_largest_uniform_factor_within_the_box(seed, log_speed):
    rng = np.random.default_rng(seed)
    limits = JointLimits(tuple(-rng.uniform(0.1, 3, 7)), tuple(rng.uniform(0.1, 3, 7)), tuple(rng.uniform(0.01, 1, 7)),
                         (math.inf,) * 7, (math.inf,) * 7)
    q = rng.uniform(limits.position_lower, limits.position_upper)
    bounds = velocity_bounds(limits, q, rng.uniform(1e-3, 1.0))
    dq = rng.normal(size=7) * 10.0**log_speed
    scaled = scale_into(dq, bounds)
    assert np.all(scaled.dq >= bounds.lower) and np.all(scaled.dq <= bounds.upper)
    assert np.allclose(scaled.dq, scaled.scale * dq, rtol=1e-12, atol=0.0)
    inside = np.all((dq >= bounds.lower) & (dq <= bounds.upper))
    assert (scaled.scale == 1.0) == inside and (scaled.limited == ()) == inside
    if not inside:  # maximal: a slightly larger factor leaves the box at one of the named joints
        larger = min(1.0, scaled.scale * (1 + 1e-9)) * dq
        outside = np.flatnonzero((larger < bounds.lower) | (larger > bounds.upper))
        assert set(outside) <= set(scaled.limited) and outside.size


def _random_state(rng, model, limits, near_limit: bool):
    q = rng.uniform(np.maximum(limits.position_lower, -JOINT_ANGLE_LIMIT), np.minimum(limits.position_upper, JOINT_ANGLE_LIMIT))
    if near_limit:  # some joints within a few mrad of a position limit, either side
        joints = rng.random(7) < 0.4
        at_upper = rng.random(7) < 0.5
        gap = rng.uniform(0.0, 5e-3, 7)
        q = np.where(joints, np.where(at_upper, np.array(limits.position_upper) - gap, np.array(limits.position_lower) + gap), q)
    return q, model.generalized_jacobian(model.configuration(q))


def _within(dq, bounds):
    return np.all(dq >= bounds.lower - EXACT) and np.all(dq <= bounds.upper + EXACT)


@settings(max_examples=150, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    index=st.integers(0, len(RESOLVERS) - 1),
    log_twist=st.floats(-6, math.log10(TWIST_LIMIT)),
    log_rate=st.floats(-6, math.log10(JOINT_RATE_LIMIT)),
    near_limit=st.booleans(),
    period=st.sampled_from([1e-3, 0.1, 1.0]),
)
def test_no_answer_leaves_the_limits_and_ok_means_no_limit_acted(seed, index, log_twist, log_rate, near_limit, period):
    model = shared_paper_model()
    limits = model.limits
    rng = np.random.default_rng(seed)
    q, jacobian = _random_state(rng, model, limits, near_limit)
    twist = rng.uniform(-1, 1, 6) * 10.0**log_twist
    dq_now = rng.uniform(-1, 1, 7) * 10.0**log_rate
    bounds = velocity_bounds(limits, q, period)
    name, parameters = RESOLVERS[index]
    result = resolve(make_resolver(name, parameters), jacobian, twist, dq_now, VS, bounds=bounds)
    d = result.diagnostics
    assert _within(result.dq, bounds), (result.status, d.notes)
    assert 0.0 <= d.limit_scale <= 1.0
    if result.status is Status.OK:
        assert d.limit_scale == 1.0 and d.limited_joints == ()
    if d.limit_scale < 1.0 or d.limited_joints:
        assert result.status is not Status.OK and d.limited_joints and d.notes
    if result.status is Status.FAILED:
        assert np.all(result.dq == 0.0)
    exact_task = d.damping == 0.0 and (name != "qp" or result.details.stage in ("hard", "slack"))
    if 0.0 < d.limit_scale < 1.0 and exact_task:  # the path is kept: J dq = s x_dot
        assert np.linalg.norm(jacobian @ result.dq - d.limit_scale * twist) <= 1e-8 * max(1.0, d.limit_scale * np.linalg.norm(twist))


def _task_feasible_within(bounds, particular, normal, margin=1e-6) -> bool:
    """Is there a z with lower <= p + z n <= upper (shrunk by ``margin``)? Interval intersection."""
    lo, hi = -math.inf, math.inf
    for p, n, low, up in zip(particular, normal, bounds.lower + margin, bounds.upper - margin):
        if abs(n) < 1e-12:
            if not low <= p <= up:
                return False
            continue
        a, b = (low - p) / n, (up - p) / n
        lo, hi = max(lo, min(a, b)), min(hi, max(a, b))
    return lo <= hi


@settings(max_examples=120, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    backend=st.sampled_from(BACKEND_NAMES),
    log_twist=st.floats(-3, 0),
    near_limit=st.booleans(),
)
def test_qp_keeps_the_task_exact_when_it_is_feasible_within_the_limits(seed, backend, log_twist, near_limit):
    model = shared_paper_model()
    rng = np.random.default_rng(seed)
    q, jacobian = _random_state(rng, model, model.limits, near_limit)
    twist = rng.uniform(-1, 1, 6) * 10.0**log_twist
    bounds = velocity_bounds(model.limits, q, 0.1)
    pinv_result = resolve(make_resolver("pinv"), jacobian, twist, np.zeros(7), VS)
    if pinv_result.diagnostics.damping > 0.0:
        return  # near-singular: the equality is relaxed by design
    from solvers.linalg import pseudoinverse

    pinv = pseudoinverse(jacobian)
    particular = pinv.matrix @ twist
    if pinv.null_vector is None or not _task_feasible_within(bounds, particular, pinv.null_vector):
        return
    result = resolve(make_resolver("qp", QpParameters(backend=backend)), jacobian, twist, np.zeros(7), VS, bounds=bounds)
    assert result.status is not Status.FAILED
    assert _within(result.dq, bounds)
    assert result.diagnostics.task_residual <= 1e-8 * max(1.0, float(np.linalg.norm(twist))), result.diagnostics.notes
    assert result.details.stage != "relaxed"


def test_the_paper_state_with_a_1000_m_per_s_twist_is_degraded_within_limits():
    model = shared_paper_model()
    q = np.array(PAPER_Q0)
    jacobian = model.generalized_jacobian(model.configuration(q))
    bounds = velocity_bounds(model.limits, q)
    twist = np.array([1000.0, 0, 0, 0, 0, 0])
    for name, parameters in RESOLVERS:
        result = resolve(make_resolver(name, parameters), jacobian, twist, np.zeros(7), VS, bounds=bounds)
        assert result.status is Status.DEGRADED, (name, result.diagnostics.notes)
        assert np.abs(result.dq).max() <= model.limits.velocity[0] * (1 + 1e-12)
        assert result.diagnostics.limited_joints


def test_qp_floor_against_a_position_limit_the_limit_wins():
    """A joint 1e-5 rad below its upper limit cannot also keep |theta_dot| >= v_s upwards: the
    QP answers within the limit and says the floor gave way."""
    model = shared_paper_model()
    q = np.array(PAPER_Q0)
    q[2] = model.limits.position_upper[2] - 1e-5
    jacobian = model.generalized_jacobian(model.configuration(q))
    bounds = velocity_bounds(model.limits, q, 0.1)
    assert bounds.upper[2] < VS
    dq_now = np.full(7, 2 * VS)  # keep policy: every floor on the + side
    result = resolve(make_resolver("qp"), jacobian, np.zeros(6), dq_now, VS, bounds=bounds)
    assert _within(result.dq, bounds) and result.status is Status.DEGRADED
    assert any(note.code == "floor_beyond_limits" and 2 in note.joints for note in result.diagnostics.notes)


def test_outside_the_position_limits_is_failed_with_the_zero_command():
    model = shared_paper_model()
    q = np.array(PAPER_Q0)
    q[1] = 100.0
    jacobian = model.generalized_jacobian(model.configuration(q))
    for name, parameters in RESOLVERS:
        result = resolve(make_resolver(name, parameters), jacobian, np.full(6, 0.01), np.zeros(7), VS,
                         bounds=velocity_bounds(model.limits, q))
        assert result.status is Status.FAILED and np.all(result.dq == 0.0)
        assert result.diagnostics.limited_joints == (1,) and "joint 1" in result.diagnostics.notes[0].message


def test_a_joint_at_its_limit_driven_further_stops_the_command_as_failed():
    limits = _paper_limits()
    model = shared_paper_model()
    q = np.array(PAPER_Q0)
    q[0] = limits.position_upper[0]
    jacobian = model.generalized_jacobian(model.configuration(q))
    bounds = velocity_bounds(limits, q)
    direction = np.zeros(7)
    direction[0] = 0.01
    twist = jacobian @ direction  # pinv's answer moves joint 0 upwards (among others)
    result = resolve(make_resolver("pinv"), jacobian, twist, np.zeros(7), VS, bounds=bounds)
    assert result.status is Status.FAILED and np.all(result.dq == 0.0) and result.diagnostics.limit_scale == 0.0
    assert 0 in result.diagnostics.limited_joints


def test_requests_may_tighten_but_never_loosen():
    limits = _paper_limits()
    tighter = limits.tightened({"velocity": [0.01] * 7, "position_lower": [-1.0] * 7})
    assert tighter.velocity == (0.01,) * 7 and tighter.position_lower == (-1.0,) * 7
    assert tighter.position_upper == limits.position_upper
    with pytest.raises(LimitLooseningError, match=r"velocity\[3\]") as error:
        limits.tightened({"velocity": [0.01, 0.01, 0.01, 1.0, 0.01, 0.01, 0.01]})
    assert error.value.kind == "velocity" and error.value.joint == 3
    with pytest.raises(LimitLooseningError, match="position_lower"):
        limits.tightened({"position_lower": [-10.0] * 7})
    with pytest.raises(RobotDescriptionError, match="7 entries"):
        limits.tightened({"torque": [1.0] * 3})
    with pytest.raises(RobotDescriptionError, match="must be > 0"):
        limits.tightened({"velocity": [0.0] * 7})
    with pytest.raises(RobotDescriptionError, match="must not exceed"):
        limits.tightened({"position_lower": [1.0] * 7, "position_upper": [0.5] * 7})


@settings(max_examples=200, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), kernel=st.sampled_from([0, 1, 2]), log_speed=st.floats(-3, 3))
def test_feasible_task_scale_is_the_linear_programme_optimum(seed, kernel, log_speed):
    """The vertex enumeration (kernel <= 1) against HiGHS on the same LP, and feasibility of s."""
    from scipy.optimize import linprog

    rng = np.random.default_rng(seed)
    n = 7
    particular = rng.normal(size=n) * 10.0**log_speed
    basis = np.linalg.qr(rng.normal(size=(n, kernel)))[0] if kernel else np.zeros((n, 0))
    lower, upper = -rng.uniform(0.0, 1.0, n), rng.uniform(0.0, 1.0, n)
    lower[rng.random(n) < 0.2] = -np.inf
    upper[rng.random(n) < 0.1] = 0.0
    scale = feasible_task_scale(particular, basis, lower, upper)
    rows = np.hstack([particular[:, None], basis])
    fu, fl = np.isfinite(upper), np.isfinite(lower)
    reference = linprog(np.eye(1, kernel + 1)[0] * -1.0, A_ub=np.vstack([rows[fu], -rows[fl]]),
                        b_ub=np.concatenate([upper[fu], -lower[fl]]), bounds=[(0, 1)] + [(None, None)] * kernel,
                        method="highs")
    assert reference.status == 0
    assert scale == pytest.approx(reference.x[0], rel=1e-9, abs=1e-12)


def test_a_joint_exactly_at_its_limit_gets_finite_bounds_at_the_shortest_period():
    from solvers.limits import MIN_CONTROL_PERIOD

    limits = _paper_limits()
    q = np.array(limits.position_upper)
    bounds = velocity_bounds(limits, q, MIN_CONTROL_PERIOD, 1.0)
    assert np.all(np.isfinite(bounds.lower)) and np.all(bounds.upper == 0.0)
    with pytest.raises(ValueError, match="control_period"):
        velocity_bounds(limits, q, 1e-320)
