"""One home per equation: each compiled function of solvers._native that has a Python reference
carries its name and gives the reference's answers on the same inputs.

    solvers.resolvers.gpm.gpm_step        _native.gpm_step      eqs. 8-11, any kernel dimension
    solvers.linalg.damping_for            _native.damping_for   the damping schedule
    solvers.resolvers.qp.signs.keep_signs _native.keep_signs    the keep sign policy
    solvers.limits.velocity_box           _native.velocity_box  the joint limits' velocity box
    solvers.limits.scale_factor           _native.scale_factor  the safety layer's uniform scaling
    solvers.limits.at_bounds              _native.at_bounds     a bounded answer's held joints
    solvers.simulation.plants.joint_servo.JointServo  _native.JointServo  the servo plant's physics
        steps (eqs. 6-7), a class: tested in tests/solvers/simulation/test_joint_servo.py
    solvers.resolvers.qp.intervals.choose_interval  _native.choose_interval  the interval sign
        policy: tested in tests/solvers/resolvers/qp/test_intervals.py
    solvers.resolvers.qp.preview.plan_null_path  _native.plan_null_path  the preview plan: tested
        in tests/solvers/resolvers/qp/test_preview.py
    solvers.model.momentum_velocity       _native.momentum_velocity  eq. 3's [J_bm theta_dot; theta_dot]:
        tested in tests/solvers/test_kinematics_twins.py, with solvers._kinematics' twins

The enums cross by name: _native.GpmFactor's members are the factors GpmParameters accepts, and
_native.LineStage's are the values of the QP stages it solves in closed form.
"""

from __future__ import annotations

import numpy as np
import pytest

from solvers import _native
from solvers.limits import at_bounds, scale_factor, velocity_box
from solvers.linalg import MAX_DAMPING, SINGULAR_THRESHOLD, damping_for, pseudoinverse
from solvers.resolvers.gpm import FACTORS, gpm_step
from solvers.resolvers.qp.problem import Stage
from solvers.resolvers.qp.signs import ZERO_FRACTION, keep_signs
from tests.conftest import VS, random_arm_state


def test_enums_cross_by_name():
    assert tuple(_native.GpmFactor.__members__) == FACTORS
    assert set(_native.LineStage.__members__) == {Stage.HARD.value, Stage.SLACK.value}


def _null_rows(jacobian):
    """An orthonormal basis of ker J as rows, by the solvers' SVD."""
    return pseudoinverse(jacobian).null_rows


@pytest.mark.parametrize("factor", FACTORS)
@pytest.mark.parametrize("task_rows", [6, 5, 3, 7])  # kernels of dimension 1, 2, 4 and 0 on 7 joints
@pytest.mark.parametrize("seed", range(6))
def test_gpm_step_twin_equals_the_reference(factor, task_rows, seed):
    rng = np.random.default_rng(seed)
    jac, twist, dq_now = random_arm_state(rng, speed=3.0)
    jac, twist = jac[:task_rows], twist[:task_rows]
    if task_rows == 7:  # square: no null space at all
        jac, twist = rng.normal(size=(7, 7)), rng.normal(size=7) * 0.01
    null_rows = _null_rows(jac)
    assert null_rows.shape == (7 - min(task_rows, 7), 7)
    particular = np.linalg.pinv(jac) @ twist
    dq_now[seed % 7] = VS  # one joint at the pole: guarded alike
    for lam in (-1.0, 1.0):  # descending H (gate mostly open) and ascending it (gate closed)
        lam = lam * 1e-12 if factor == "constant" else lam
        arguments = (dq_now, particular, null_rows, VS, 1e-6, lam, 1e-4)
        reference = gpm_step(*arguments, factor)
        twin = _native.gpm_step(*arguments, _native.GpmFactor.__members__[factor])
        scale = np.linalg.norm(reference[0]) + 1e-300
        assert np.linalg.norm(twin[0] - reference[0]) <= 1e-12 * scale
        assert twin[1:3] == pytest.approx(reference[1:3], rel=1e-12, abs=0.0)
        for got, expected in zip(twin[3:], reference[3:]):
            assert got == pytest.approx(expected, rel=1e-10, abs=1e-300)


def test_gpm_step_twins_fail_alike_when_the_pole_guard_underflows():
    arguments = (np.zeros(7), np.zeros(7), np.zeros((1, 7)), 1e-170, 1e-6, -1.0, 1e-4)
    with pytest.raises(ValueError, match="pole"):
        gpm_step(*arguments, "balanced")
    with pytest.raises(ValueError, match="pole"):
        _native.gpm_step(*arguments, _native.GpmFactor.balanced)


def test_damping_for_twin_equals_the_reference():
    for sigma_min in [*np.linspace(0.0, 2 * SINGULAR_THRESHOLD, 41), 1e-300, SINGULAR_THRESHOLD * (1 - 1e-16)]:
        for threshold, max_damping in ((SINGULAR_THRESHOLD, MAX_DAMPING), (0.3, 0.05)):
            assert _native.damping_for(sigma_min, threshold, max_damping) == damping_for(sigma_min, threshold, max_damping)


def test_keep_signs_twin_equals_the_reference():
    rng = np.random.default_rng(3)
    zero = ZERO_FRACTION * VS
    edges = np.array([VS, -VS, VS * (1 - 1e-15), -VS * (1 - 1e-15), 0.0, -0.0, zero, -zero, 2 * zero, -2 * zero])
    for _ in range(200):
        dq_now = rng.choice(np.concatenate([edges, rng.normal(size=10) * 2 * VS]), size=7)
        particular = rng.choice(np.concatenate([edges, rng.normal(size=10) * 2 * VS]), size=7)
        assert np.array_equal(_native.keep_signs(dq_now, particular, VS, ZERO_FRACTION),
                              keep_signs(dq_now, particular, VS))


def test_the_fast_lane_applies_the_keep_policy():
    """solve_line with no signs given chooses them by the keep policy: the twin's answer."""
    rng = np.random.default_rng(5)
    from solvers.resolvers.qp.constraints import QpConstraints
    from solvers.resolvers.qp.line import solve_line
    from solvers.parameters import QpParameters

    for _ in range(50):
        jac, twist, dq_now = random_arm_state(rng, speed=1.0)
        task_null = _null_rows(jac)[0]
        particular = np.linalg.pinv(jac) @ twist
        parameters = QpParameters()
        unbounded = QpConstraints(VS * (1.0 + parameters.margin), None, None, np.inf, dq_now)
        _, _, chosen = solve_line(task_null, particular, dq_now, None, VS, unbounded, parameters)
        assert chosen == keep_signs(dq_now, particular, VS).tolist()


def _random_limits(rng, n=7):
    """(3, n) rows q_min, q_max, v_max with some joints unlimited (+-inf)."""
    lower = -rng.uniform(0.1, 3.0, n)
    upper = rng.uniform(0.1, 3.0, n)
    speed = rng.uniform(0.01, 1.0, n)
    free = rng.random(n) < 0.2
    lower[free], upper[free] = -np.inf, np.inf
    return np.array([lower, upper, speed])


@pytest.mark.parametrize("seed", range(20))
def test_velocity_box_twin_equals_the_reference(seed):
    rng = np.random.default_rng(seed)
    limits = _random_limits(rng)
    q = rng.uniform(-3.5, 3.5, 7)  # some joints outside their position limits
    q[rng.integers(7)] = limits[1][0] if np.isfinite(limits[1][0]) else 0.0  # one exactly at a limit
    rate = rng.uniform(0.5, 1e5)
    expected, compiled = velocity_box(q, limits, rate), _native.velocity_box(q, limits, rate)
    np.testing.assert_array_equal(compiled[0], expected[0])
    np.testing.assert_array_equal(compiled[1], expected[1])
    assert compiled[2] == expected[2]


def test_velocity_box_twins_refuse_a_non_finite_q():
    limits = _random_limits(np.random.default_rng(0))
    q = np.zeros(7)
    q[3] = np.nan
    for function in (velocity_box, _native.velocity_box):
        with pytest.raises(ValueError, match="finite"):
            function(q, limits, 5.0)


@pytest.mark.parametrize("seed", range(20))
def test_scale_factor_and_at_bounds_twins_equal_the_references(seed):
    rng = np.random.default_rng(seed)
    limits = _random_limits(rng)
    lower, upper, _ = velocity_box(np.zeros(7), limits, 5.0)
    dq = rng.normal(0.0, 1.0, 7) * rng.choice([0.01, 0.5, 3.0])
    dq[rng.integers(7)] = upper[0] if np.isfinite(upper[0]) else 0.0  # one exactly on a bound
    for tolerance in (0.0, 1e-9, 1e-3):
        assert _native.scale_factor(dq, lower, upper, tolerance) == scale_factor(dq, lower, upper, tolerance)
        assert _native.at_bounds(dq, lower, upper, tolerance) == at_bounds(dq, lower, upper, tolerance)
