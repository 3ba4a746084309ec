"""Injected QP backend faults, beyond tests/solvers/resolvers/qp/test_fallbacks.py.

That file forces one fault per backend. Here the backends *lie* in ways chosen by hypothesis
(answers perturbed from the true optimum by 1e-15 to 1e3 v_s, NaN, inf, wrong sizes, "solved"
with garbage), fail only in one stage, fail intermittently, raise exotic exceptions or overrun
the time limit, and every answer is checked from outside the resolver against the slack QP's
constraints (docs/qp.md: J* theta_dot = x_dot, sigma_i theta_dot_i + s_i >= v_s (1 + margin), s >= 0):
the resolver must never return an answer it has not verified, and its status must be honest
(``degraded`` whenever a fallback ran or something was relaxed).
"""

import itertools
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from solvers.resolvers import Status, make_resolver, resolve
from solvers.resolvers.qp import BACKENDS, QpParameters, QpSolution, Stage
from tests.conftest import SINGULAR_Q
from tests.solvers.resolvers.qp.cases import V_S, feasible_task

REAL = dict(BACKENDS)
MARGIN = QpParameters.keep_signs().margin
#: The resolver's own tolerances (verify.py) plus its rounding of sub-tolerance slack to zero.
RESIDUAL_TOL = 1e-8
FLOOR_TOL = 2e-6 * V_S


def _independently_valid(task, result) -> list[str]:
    """What is wrong with a QP answer, judged from the task alone (not from the resolver's data)."""
    dq = result.dq
    details = result.details
    problems = []
    if not np.all(np.isfinite(dq)):
        return ["non-finite dq"]
    residual = np.linalg.norm(task.jacobian @ dq - task.twist)
    if details.stage != "relaxed" and residual > RESIDUAL_TOL:
        problems.append(f"task residual {residual:.3g}")
    if details.backend != "pinv":  # pinv is the declared last resort: floors are not promised
        slack = np.asarray(details.slack)
        signs = np.asarray(details.signs)
        if np.any(slack < 0):
            problems.append("negative slack")
        shortfall = V_S * (1 + MARGIN) - (signs * dq + slack)
        if np.any(shortfall > FLOOR_TOL):
            problems.append(f"floor violated by {shortfall.max():.3g} rad/s beyond the reported slack")
    return problems


def _honest(result) -> list[str]:
    d = result.details
    problems = []
    relaxed_something = bool(d.fallbacks) or d.stage != "hard" or d.backend == "pinv"
    if relaxed_something and result.status is Status.OK:
        problems.append(f"status ok although stage={d.stage} fallbacks={d.fallbacks}")
    if result.status is Status.OK and result.diagnostics.notes:
        problems.append("ok with notes")
    if d.fallbacks and not {"fallback", "all_backends_failed"} & {n.code for n in result.diagnostics.notes}:
        problems.append("fallback not mentioned in the notes")
    return problems


def _solve(task, **parameters):
    return resolve(make_resolver("qp", QpParameters.keep_signs(**parameters)), task.jacobian, task.twist, task.dq_now, V_S)


@pytest.fixture(scope="module")
def tasks(paper_model):
    rng = np.random.default_rng(6)
    return [feasible_task(paper_model, rng, speed)[0] for speed in (1.0, 10.0, 300.0)]


# -- liars ------------------------------------------------------------------------------------------
def _liar(kind: str, scale: float, direction_seed: int):
    """A backend that answers the true optimum (from the real daqp) spoiled in one way."""

    def backend(problem, stage, settings_):
        truth = REAL["daqp"](problem, stage, settings_)
        if not truth.found:
            return truth  # keeps the stage logic (infeasible -> next stage) intact
        x = np.array(truth.x, dtype=float)
        rng = np.random.default_rng(direction_seed)
        if kind == "perturbed":
            x = x + scale * rng.normal(size=x.size)
        elif kind == "nan":
            x[rng.integers(x.size)] = np.nan
        elif kind == "inf":
            x[rng.integers(x.size)] = np.inf
        elif kind == "truncated":
            x = x[:-1]
        elif kind == "negative_slack" and problem.layout(stage).s is not None:
            x[problem.layout(stage).s] -= max(scale, 1e-3)  # in units of v_s: beyond the tolerance
        elif kind in ("zeros", "negative_slack"):  # no slack block in the hard stage: lie with zeros
            x = np.zeros_like(x)
        return QpSolution(found=True, x=x, status="solved", iterations=1)

    return backend


LIES = st.sampled_from(["perturbed", "nan", "inf", "truncated", "zeros", "negative_slack"])


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(lie=LIES, log_scale=st.floats(-15, 3), seed=st.integers(0, 2**16), which=st.integers(0, 2),
       liars=st.sets(st.sampled_from(list(REAL)), min_size=1))
def test_no_unverified_answer_whatever_the_backends_claim(monkeypatch, tasks, lie, log_scale, seed, which, liars):
    task = tasks[which]
    for name in liars:
        monkeypatch.setitem(BACKENDS, name, _liar(lie, 10.0**log_scale, seed))  # scaled units: v_s
    result = _solve(task)
    assert _independently_valid(task, result) == []
    assert _honest(result) == []
    if result.details.backend in liars and lie != "perturbed":
        pytest.fail(f"a {lie} answer from {result.details.backend} was accepted")
    if result.details.backend in liars:  # a perturbation small enough to pass verification
        assert 10.0**log_scale <= 1e-4


# -- stage-specific and intermittent faults ---------------------------------------------------------
def _fails_in(stage_to_break: Stage, real: str):
    def backend(problem, stage, settings_):
        if stage is stage_to_break:
            raise RuntimeError(f"injected fault in the {stage} stage")
        return REAL[real](problem, stage, settings_)

    return backend


def test_fault_only_in_the_slack_stage_falls_back_with_the_slack_answer_of_the_next(monkeypatch, paper_model):
    # zero current velocity and a tiny twist: the hard floors are infeasible, the slack stage runs
    rng = np.random.default_rng(3)
    jacobian = paper_model.generalized_jacobian(paper_model.configuration(rng.uniform(-2, 2, 7)))
    task_args = (jacobian, jacobian @ (rng.normal(size=7) * 1e-4), np.zeros(7), V_S)
    monkeypatch.setitem(BACKENDS, "nullspace", _fails_in(Stage.SLACK, "nullspace"))
    result = resolve(make_resolver("qp", QpParameters.keep_signs()), *task_args)
    if result.details.stage == "hard":
        pytest.fail("test premise: this state should need the slack stage")
    assert result.details.backend == "daqp" and result.details.stage == "slack"
    assert result.status is Status.DEGRADED
    assert "slack stage raised RuntimeError" in result.details.fallbacks[0].reason
    assert result.diagnostics.task_residual <= RESIDUAL_TOL


def test_fault_only_in_the_relaxed_stage_of_a_singular_state(monkeypatch, paper_model):
    # sigma_min(J*) ~ 3e-9 here: the resolver starts at the relaxed stage (task equality slackened)
    jacobian = paper_model.generalized_jacobian(paper_model.configuration(SINGULAR_Q))
    twist = np.array([0.01, 0.0, 0.0, 0.0, 0.01, 0.0])
    monkeypatch.setitem(BACKENDS, "nullspace", _fails_in(Stage.RELAXED, "nullspace"))
    result = resolve(make_resolver("qp"), jacobian, twist, np.full(7, 0.01), V_S)
    assert result.status is Status.DEGRADED
    assert np.all(np.isfinite(result.dq))
    assert result.details.fallbacks[0].backend == "nullspace"
    assert result.details.backend in ("daqp", "proxsuite", "osqp", "pinv")


def test_intermittent_faults_over_a_sequence_keep_every_status_honest(monkeypatch, tasks):
    calls = itertools.count()

    def flaky(problem, stage, settings_):
        if next(calls) % 3 == 0:
            raise ConnectionError("injected intermittent fault")
        return REAL["nullspace"](problem, stage, settings_)

    monkeypatch.setitem(BACKENDS, "nullspace", flaky)
    seen = set()
    for task in tasks * 4:
        result = _solve(task)
        assert _independently_valid(task, result) == [] and _honest(result) == []
        seen.add((result.details.backend, result.status))
    assert ("daqp", Status.DEGRADED) in seen  # the faults did happen, and were reported


@pytest.mark.parametrize("exception", [MemoryError, RecursionError, TimeoutError, OverflowError, KeyError])
def test_any_backend_exception_is_a_fallback_not_a_crash(monkeypatch, tasks, exception):
    def broken(problem, stage, settings_):
        raise exception("injected")

    monkeypatch.setitem(BACKENDS, "nullspace", broken)
    result = _solve(tasks[1])
    assert result.status is Status.DEGRADED and result.details.backend == "daqp"
    assert exception.__name__ in result.details.fallbacks[0].reason


def test_a_backend_over_its_time_limit_only_once_is_used_again_next_time(monkeypatch, tasks):
    slow_calls = itertools.count()

    def sometimes_slow(problem, stage, settings_):
        if next(slow_calls) == 0:
            time.sleep(0.2)  # well over the limit even on a loaded machine
        return REAL["nullspace"](problem, stage, settings_)

    monkeypatch.setitem(BACKENDS, "nullspace", sometimes_slow)
    # 0.05 s: a generous limit for the real backends on a loaded 2-core machine (10 ms was flaky)
    first = _solve(tasks[1], time_limit_s=0.05)
    second = _solve(tasks[1], time_limit_s=0.05)
    assert "time limit" in first.details.fallbacks[0].reason and first.status is Status.DEGRADED
    assert second.details.backend == "nullspace" and not second.details.fallbacks
    np.testing.assert_allclose(first.dq, second.dq, atol=1e-7)  # the fallback answered the same problem


def test_wrong_status_flags_are_not_trusted(monkeypatch, tasks):
    def solved_but_says_infeasible(problem, stage, settings_):
        truth = REAL["daqp"](problem, stage, settings_)
        return QpSolution(found=False, x=truth.x, status="solved", infeasible=False)

    def infeasible_at_the_last_stage(problem, stage, settings_):
        return QpSolution(found=False, x=None, status="primal infeasible", infeasible=True)

    for broken in (solved_but_says_infeasible, infeasible_at_the_last_stage):
        monkeypatch.setitem(BACKENDS, "nullspace", broken)
        monkeypatch.setitem(BACKENDS, "daqp", broken)
        result = _solve(tasks[0])
        assert result.details.backend in ("proxsuite", "osqp")
        assert result.status is Status.DEGRADED
        assert _independently_valid(tasks[0], result) == []
