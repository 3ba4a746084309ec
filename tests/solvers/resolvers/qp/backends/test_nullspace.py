"""The specialised null-space path against the generic QP (DAQP and OSQP on the full problem)."""

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from solvers.resolvers import VelocityTask
from solvers.resolvers.qp import BACKENDS, AdvancedQp, QpParameters, SlackQp, SolverSettings, Stage
from solvers.resolvers.qp.backends.nullspace import first_feasible_stage

from ..cases import V_S, feasible_task, random_task, speed_limited

POSITION = slice(0, 3)  # the 3-D position task: a 4-D null space, solved as a tiny DAQP QP


def _compare(problem, stage, atol=1e-7):
    reduced = BACKENDS["nullspace"](problem, stage, SolverSettings())
    generic = BACKENDS["daqp"](problem, stage, SolverSettings())
    assert reduced.found == generic.found and reduced.infeasible == generic.infeasible
    if reduced.found:
        np.testing.assert_allclose(reduced.x * V_S, generic.x * V_S, atol=atol, rtol=0)
        qp = problem.standard_form(stage)
        assert qp.objective(reduced.x) <= qp.objective(generic.x) + 1e-9 * (1 + abs(qp.objective(generic.x)))
    return reduced


@pytest.mark.parametrize("rows", [slice(None), POSITION], ids=["twist-6d", "position-3d"])
@pytest.mark.parametrize("stage", [Stage.HARD, Stage.SLACK])
@settings(max_examples=100, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), log_speed=st.floats(0.0, 3.0), feasible=st.booleans(),
       continuity=st.sampled_from([0.0, 0.3, 1.0, 10.0]), limit=st.sampled_from([3.0, 30.0, 300.0]))
def test_reduced_path_matches_the_generic_qp(paper_model, rows, stage, seed, log_speed, feasible, continuity, limit):
    """With a speed limit: without one, a multi-dimensional null space can make the floors feasible
    only at |u| ~ 1e6..1e9 v_s, where the generic solvers are no longer reliable (docs/qp.md)."""
    rng = np.random.default_rng(seed)
    speed = 10**log_speed
    task = (feasible_task(paper_model, rng, speed, rows=rows)[0] if feasible
            else random_task(paper_model, rng, speed, rows=rows))
    assume(not task.pinv.damped)  # near-singular: the equality is relaxed, not reducible
    dq_max = limit * speed * V_S
    problem = SlackQp.from_task(speed_limited(task, dq_max), QpParameters.keep_signs(continuity_weight=continuity))
    _compare(problem, stage)


def test_both_outcomes_of_the_hard_stage_are_exercised(paper_model, rng):
    outcomes = set()
    for i in range(30):
        task = feasible_task(paper_model, rng, 5.0)[0] if i % 2 else random_task(paper_model, rng, 1.0)
        outcomes.add(_compare(SlackQp.from_task(task, QpParameters.keep_signs()), Stage.HARD).found)
    assert outcomes == {True, False}


def test_slack_stage_breakpoints_are_exact(paper_model, rng):
    """Slack stage at low speed (many floors cross): the closed form equals the generic optimum."""
    for _ in range(30):
        problem = SlackQp.from_task(random_task(paper_model, rng, 0.5), QpParameters.keep_signs(advanced=AdvancedQp(slack_quadratic_weight=5.0)))
        solution = _compare(problem, Stage.SLACK, atol=1e-9)
        assert np.any(solution.x[7:] > 0)


def test_square_jacobian_has_no_null_space(paper_model, rng):
    jacobian = np.hstack([paper_model.generalized_jacobian(paper_model.configuration(np.ones(7) * 0.3))[:, :6]])
    task = VelocityTask(jacobian, rng.normal(size=6) * 0.01, np.zeros(6), V_S)
    problem = SlackQp.from_task(task, QpParameters.keep_signs())
    stage = first_feasible_stage(problem)
    _compare(problem, stage)
    np.testing.assert_allclose(BACKENDS["nullspace"](problem, stage, SolverSettings()).x[:6], problem.reference)


def test_relaxed_stage_is_not_reducible(paper_model, rng):
    problem = SlackQp.from_task(random_task(paper_model, rng, 1.0), QpParameters.keep_signs())
    solution = BACKENDS["nullspace"](problem, Stage.RELAXED, SolverSettings())
    assert not solution.found and not solution.infeasible and "unsupported" in solution.status
