"""Forced backend failures: the resolver falls back, reports why, and never returns garbage."""

import time

import numpy as np
import pytest

from solvers.resolvers import Status, VelocityTask, make_resolver, resolve
from solvers.resolvers.qp import BACKENDS, QpParameters, QpSolution

from .cases import V_S, feasible_task, singular_task


def _raises(problem, stage, settings):
    raise RuntimeError("injected fault")


def _not_converged(problem, stage, settings):
    return QpSolution(found=False, x=None, status="maximum iterations reached", iterations=4000)


def _wrong_answer(problem, stage, settings):
    """Claims 'solved' but returns zeros: violates the task (and the floors)."""
    return QpSolution(found=True, x=np.zeros(problem.layout(stage).size), status="solved")


def _false_infeasible(problem, stage, settings):
    return QpSolution(found=False, x=None, status="primal infeasible", infeasible=True)


def _wrong_shape(problem, stage, settings):
    return QpSolution(found=True, x=np.ones(3), status="solved")


def _not_a_solution(problem, stage, settings):
    return {"x": [0.0]}


def _slow(problem, stage, settings):
    time.sleep(0.05)
    return BACKENDS_ORIGINAL["daqp"](problem, stage, settings)


BACKENDS_ORIGINAL = dict(BACKENDS)
FAULTS = {
    "raises": (_raises, "raised RuntimeError: injected fault"),
    "not_converged": (_not_converged, "maximum iterations reached"),
    "wrong_answer": (_wrong_answer, "failed verification"),
    "false_infeasible": (_false_infeasible, "falsely reported infeasible"),
    "wrong_shape": (_wrong_shape, "shape"),
    "not_a_solution": (_not_a_solution, "not a QpSolution"),
}


@pytest.fixture
def task(paper_model, rng):
    return feasible_task(paper_model, rng, 10.0)[0]


def _run(task, **parameters):
    return resolve(make_resolver("qp", QpParameters.keep_signs(**parameters)), task.jacobian, task.twist, task.dq_now, V_S)


@pytest.mark.parametrize("primary", ["osqp", "proxsuite", "daqp"])
@pytest.mark.parametrize("fault", list(FAULTS))
def test_a_failing_backend_falls_back_to_the_next(monkeypatch, task, primary, fault):
    broken, reason = FAULTS[fault]
    monkeypatch.setitem(BACKENDS, primary, broken)
    result = _run(task, backend=primary)
    assert result.status is Status.DEGRADED
    assert result.details.backend != primary and result.details.verified
    (fallback,) = result.details.fallbacks
    assert fallback.backend == primary and reason in fallback.reason
    assert result.diagnostics.task_residual <= 1e-8 and result.details.slack == [0.0] * 7
    assert any(primary in note.message for note in result.diagnostics.notes if note.code == "fallback")


def test_the_null_space_path_falls_back_too(monkeypatch, task):
    monkeypatch.setitem(BACKENDS, "nullspace", _raises)
    result = _run(task)
    assert result.details.backend == "daqp" and result.status is Status.DEGRADED
    assert result.details.fallbacks[0].backend == "nullspace"


def test_an_answer_over_the_time_limit_is_rejected(monkeypatch, task):
    monkeypatch.setitem(BACKENDS, "daqp", _slow)
    result = _run(task, backend="daqp", time_limit_s=0.01)
    assert result.details.fallbacks[0].backend == "daqp"
    assert "time limit" in result.details.fallbacks[0].reason
    assert result.details.backend != "daqp"


def test_when_every_backend_fails_the_answer_is_pinv_degraded(monkeypatch, task):
    for name in BACKENDS:
        monkeypatch.setitem(BACKENDS, name, _raises)
    result = _run(task)
    assert result.status is Status.DEGRADED
    assert result.details.backend == "pinv"
    assert [f.backend for f in result.details.fallbacks] == ["nullspace", "daqp", "proxsuite", "osqp"]
    np.testing.assert_allclose(result.dq, np.linalg.pinv(task.jacobian) @ task.twist, atol=1e-12)
    assert result.details.verified is True  # the task is met; the floors are not promised
    assert len(result.details.slack) == 7


def test_a_damped_pinv_fallback_that_misses_the_task_is_not_verified(monkeypatch, paper_model, rng):
    """Rank-deficient J* and a twist outside its range: J^+ x_dot leaves a residual, so the last
    resort is reported unverified (the damping is in the notes, not an excuse)."""
    for name in BACKENDS:
        monkeypatch.setitem(BACKENDS, name, _raises)
    task = singular_task(paper_model, rng)
    result = _run(task)
    assert result.details.backend == "pinv" and result.status is Status.DEGRADED
    assert result.diagnostics.task_residual > 1e-3  # the 0.01 component outside the range of J
    assert result.details.verified is False
    assert any(note.code == "near_singular" and "damped" in note.message for note in result.diagnostics.notes)


def test_when_even_pinv_fails_the_status_is_failed(monkeypatch, task):
    bad_task = VelocityTask(task.jacobian, task.twist, task.dq_now, V_S)
    bad_task.particular = np.full(7, np.nan)  # J^+ x_dot itself is not finite
    resolution = make_resolver("qp").resolve(bad_task)
    assert resolution.status is Status.FAILED and resolution.dq is None
    assert resolution.details.verified is False


def test_restricted_fallback_list(monkeypatch, task):
    monkeypatch.setitem(BACKENDS, "osqp", _raises)
    result = _run(task, backend="osqp", fallbacks=("proxsuite",))
    assert result.details.backend == "proxsuite"
    monkeypatch.setitem(BACKENDS, "proxsuite", _raises)
    result = _run(task, backend="osqp", fallbacks=("proxsuite",))
    assert result.details.backend == "pinv"


def test_the_fast_lane_respects_the_time_limit(task):
    """An impossible limit: the closed form (fast lane) is rejected like every other backend."""
    result = _run(task, time_limit_s=1e-9)
    assert [f.backend for f in result.details.fallbacks] == ["nullspace", "daqp", "proxsuite", "osqp"]
    assert all("time limit" in f.reason for f in result.details.fallbacks)
    assert result.details.backend == "pinv" and result.status is Status.DEGRADED
    relaxed_limit = _run(task, time_limit_s=1.0)
    assert relaxed_limit.details.backend == "nullspace" and not relaxed_limit.details.fallbacks
