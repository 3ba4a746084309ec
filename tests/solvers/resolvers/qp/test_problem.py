"""The standard form assembled from the pieces is the slack QP as docs/qp.md states it (``SlackQp.objective``
and the constraints written out here): same objective, same feasible set."""

import numpy as np
import pytest

from solvers.resolvers.qp import AdvancedQp, QpParameters, SlackQp, Stage

from .cases import random_task, speed_limited


def _problem(paper_model, rng, dq_max=None, **parameters):
    task = speed_limited(random_task(paper_model, rng, speed=5.0), dq_max)
    return SlackQp.from_task(task, QpParameters(**parameters))


def _split(problem, stage, x):
    layout = problem.layout(stage)
    s = None if layout.s is None else x[layout.s]
    t = None if layout.t is None else x[layout.t]
    return x[layout.u], s, t


@pytest.mark.parametrize("stage", list(Stage))
def test_objective_equals_the_stated_objective_up_to_a_constant(paper_model, rng, stage):
    problem = _problem(paper_model, rng, continuity_weight=0.7,
                       advanced=AdvancedQp(slack_linear_weight=3.0, slack_quadratic_weight=2.0))
    qp = problem.standard_form(stage)
    offsets = []
    for _ in range(5):
        x = rng.normal(size=qp.layout.size) * 10
        offsets.append(problem.objective(*_split(problem, stage, x)) - qp.objective(x))
    assert np.ptp(offsets) < 1e-9 * max(1.0, abs(offsets[0]))


def _feasible_as_stated(problem, stage, x, tol=1e-9):
    u, s, t = _split(problem, stage, x)
    residual = problem.jacobian @ u - problem.target - (0.0 if t is None else t)
    ok = np.linalg.norm(residual) <= tol
    slack = np.zeros_like(u) if s is None else s
    ok &= np.all(problem.signs * u + slack >= problem.floor - tol) and np.all(slack >= -tol)
    if problem.joint_lower is not None:  # the speed limit, as the joint limits' box
        ok &= np.all(u <= problem.joint_upper + tol) and np.all(u >= problem.joint_lower - tol)
    return bool(ok)


def _standard_feasible(qp, x, tol=1e-9):
    return bool(
        np.linalg.norm(qp.A @ x - qp.b) <= tol
        and np.all(qp.G @ x >= qp.g_lo - tol) and np.all(qp.G @ x <= qp.g_hi + tol)
        and np.all(x >= qp.lb - tol) and np.all(x <= qp.ub + tol)
    )


@pytest.mark.parametrize("stage", list(Stage))
@pytest.mark.parametrize("dq_max", [None, 0.05])
def test_feasible_sets_match(paper_model, rng, stage, dq_max):
    problem = _problem(paper_model, rng, dq_max=dq_max)
    qp = problem.standard_form(stage)
    seen = {True: 0, False: 0}
    for _ in range(400):
        x = rng.normal(size=qp.layout.size) * 8
        # put the point on the equality so that the inequalities decide
        layout = problem.layout(stage)
        if layout.t is None:
            x[layout.u] += np.linalg.pinv(problem.jacobian) @ (problem.target - problem.jacobian @ x[layout.u])
        else:
            x[layout.t] = problem.jacobian @ x[layout.u] - problem.target
        if layout.s is not None and rng.random() < 0.5:
            x[layout.s] = np.abs(x[layout.s])
        expected = _feasible_as_stated(problem, stage, x, tol=1e-7)
        assert _standard_feasible(qp, x, tol=1e-7) == expected
        seen[expected] += 1
    assert seen[False] > 0  # the check can fail
    if stage is not Stage.HARD:
        assert seen[True] > 0


def test_variables_are_scaled_by_the_stribeck_velocity(paper_model, rng):
    problem = _problem(paper_model, rng, margin=0.02)
    task = problem.task
    assert problem.scale == task.stribeck_velocity
    np.testing.assert_allclose(problem.reference * problem.scale, task.particular)
    np.testing.assert_allclose(problem.target * problem.scale, task.twist)
    assert problem.floor == pytest.approx(1.02)


def test_stage_order():
    assert Stage.HARD.next is Stage.SLACK and Stage.SLACK.next is Stage.RELAXED and Stage.RELAXED.next is None
