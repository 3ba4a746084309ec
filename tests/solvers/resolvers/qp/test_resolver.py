"""Properties of the slack-QP resolver on random states of the paper arm, for every backend.

Checked against the maths (task equation, floors, KKT), not against the code: see cases.py.
"""

import dataclasses
import threading

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from solvers.resolvers import Status, VelocityTask, make_resolver, resolve
from solvers.resolvers.qp import BACKENDS as REGISTRY
from solvers.resolvers.qp import AdvancedQp, QpParameters, SlackQp, SolverSettings, Stage
from solvers.resolvers.qp.constraints import QpConstraints

from .cases import BACKENDS, V_S, feasible_task, kkt_violations, random_task, singular_task, speed_limited

SPEEDS = [1.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1000.0]
DETAIL_KEYS = {"backend", "solver_status", "iterations", "slack", "signs", "objective", "fallbacks", "verified"}
seeds = st.integers(0, 2**32 - 1)


def _run(task: VelocityTask, dq_max: float | None = None, **parameters):
    """The keep-signs qp on ``task`` through resolve(), with the joint speed limit dq_max (rad/s)
    as the joint limits' box when given."""
    resolver = make_resolver("qp", QpParameters.keep_signs(**parameters))
    task = speed_limited(task, dq_max)
    return resolve(resolver, task.jacobian, task.twist, task.dq_now, task.stribeck_velocity, bounds=task.bounds)


def _assert_floors_where_slack_is_zero(result):
    slack = np.array(result.details.slack)
    signs = np.array(result.details.signs)
    zero = slack == 0.0
    assert np.all(signs[zero] * result.dq[zero] >= V_S), (result.dq / V_S, slack)
    assert np.all(np.abs(result.dq[zero]) >= V_S)


@pytest.mark.parametrize("backend", BACKENDS)
@settings(max_examples=60, deadline=None)
@given(seed=seeds, log_speed=st.floats(0.0, 3.0))
def test_random_states_track_the_task_and_hold_floors_where_slack_is_zero(paper_model, backend, seed, log_speed):
    task = random_task(paper_model, np.random.default_rng(seed), speed=10**log_speed)
    result = _run(task, backend=backend)
    assert DETAIL_KEYS <= {f.name for f in dataclasses.fields(result.details)}
    assert np.all(np.isfinite(result.dq))
    assert result.status is not Status.FAILED
    assert result.details.verified is True
    _assert_floors_where_slack_is_zero(result)
    assert set(result.details.signs) <= {-1, 1}
    if task.pinv.damped:  # near-singular J* (random poses find some): relaxed equality, degraded
        assert result.details.stage == "relaxed" and result.status is Status.DEGRADED
        return
    assert result.diagnostics.task_residual <= 1e-8
    slack_active = any(v > 0 for v in result.details.slack)
    assert (result.status is Status.DEGRADED) == (slack_active or bool(result.details.fallbacks))


#: tasks per (backend, speed) in the exact-penalty test, and how many the first backend must answer
#: itself (the others go down the fallback chain; the final answer is checked in every case).
#: OSQP and ProxQP, first-order/proximal methods, miss some thin feasible sets (docs/qp.md):
#: ProxQP answered 164 of 200 such tasks itself at 1000 v_s (82 %; 199-200 of 200 at 1-100 v_s),
#: so 5 of 8 is the bound that a correct ProxQP meets with ~95 % probability per seed, not 6.
EXACT_CASES = 8
MIN_OWN_ANSWERS = {"nullspace": 8, "daqp": 8, "proxsuite": 5, "osqp": 6}


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("speed", SPEEDS)
def test_exact_penalty_zero_slack_whenever_a_zero_slack_solution_exists(paper_model, backend, speed):
    """dq* with |dq*_i| >= v_s (1 + margin) solves the task; the answer must then have no slack."""
    rng = np.random.default_rng(int(speed * 7) + 11)
    own, reasons = 0, []
    for _ in range(EXACT_CASES):
        task, dq_star, sigma = feasible_task(paper_model, rng, speed)
        result = _run(task, backend=backend)
        assert result.details.signs == sigma.astype(int).tolist()
        assert result.details.stage == "hard", result.details
        assert result.details.slack == [0.0] * 7
        assert np.all(np.abs(result.dq) >= V_S)
        assert np.all(sigma * result.dq >= V_S * 1.01 * (1 - 1e-6))
        assert result.diagnostics.task_residual <= 1e-8
        assert result.details.verified
        if result.details.backend == backend:
            own += 1
            assert result.status is Status.OK
        else:
            assert result.status is Status.DEGRADED and result.details.fallbacks[0].backend == backend
            reasons.append(result.details.fallbacks[0].reason)
        # optimality: no worse than the known feasible point
        problem = SlackQp.from_task(task, QpParameters.keep_signs())
        assert result.details.objective <= problem.objective(dq_star / V_S) + 1e-9
    assert own >= MIN_OWN_ANSWERS[backend], reasons


def test_a_fixed_linear_weight_alone_is_not_exact_at_high_speed(paper_model):
    """Why the hard stage exists: the single-stage slack QP with a fixed w_1 leaves slack at 1000x v_s."""
    rng = np.random.default_rng(5)
    leaked = 0
    for _ in range(20):
        task, _, _ = feasible_task(paper_model, rng, 1000.0)
        problem = SlackQp.from_task(task, QpParameters.keep_signs(advanced=AdvancedQp(slack_linear_weight=1.0)))
        solution = REGISTRY["daqp"](problem, Stage.SLACK, SolverSettings())
        assert solution.found
        leaked += bool(np.any(solution.x[7:] > 1e-6))
    assert leaked > 0


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("speed", [1.0, 30.0, 1000.0])
def test_kkt_conditions_hold_independently(paper_model, backend, speed):
    rng = np.random.default_rng(int(speed) + 101)
    stages = set()
    parameters = QpParameters.keep_signs(backend=backend)
    for i in range(12):
        task = feasible_task(paper_model, rng, speed)[0] if i % 2 else random_task(paper_model, rng, speed)
        result = _run(task, backend=backend)
        stage = result.details.stage
        stages.add(stage)
        slack = np.array(result.details.slack)
        problems = kkt_violations(task, parameters, np.array(result.details.signs), result.dq, slack, hard=stage == "hard")
        assert not problems, (stage, problems)
    assert stages == {"hard", "slack"}


def test_kkt_check_rejects_a_non_optimal_point(paper_model, rng):
    """The independent KKT check can fail: the known feasible dq* is (almost surely) not optimal."""
    task, dq_star, sigma = feasible_task(paper_model, rng, 10.0)
    assert kkt_violations(task, QpParameters.keep_signs(), sigma, dq_star, np.zeros(7), hard=True)


@pytest.mark.parametrize("backend", BACKENDS)
def test_speed_limit_is_respected(paper_model, rng, backend):
    for _ in range(10):
        task = random_task(paper_model, rng, speed=20.0)
        dq_max = 1.2 * float(np.abs(task.particular).max())
        result = _run(task, backend=backend, dq_max=dq_max)
        assert np.all(np.abs(result.dq) <= dq_max * (1 + 1e-9))
        assert result.details.verified
        if result.details.stage != "relaxed":
            assert result.diagnostics.task_residual <= 1e-8


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_twist_the_speed_limit_cannot_follow_is_followed_more_slowly(paper_model, rng, backend):
    task = random_task(paper_model, rng, speed=50.0)
    dq_max = 0.1 * float(np.abs(task.particular).max())
    result = _run(task, backend=backend, dq_max=dq_max)
    assert result.status is Status.DEGRADED
    scale = result.diagnostics.limit_scale
    assert 0.0 < scale < 1.0
    assert np.all(np.abs(result.dq) <= dq_max * (1 + 1e-9))
    # the direction of the twist is kept: J theta_dot = scale x_dot
    assert np.linalg.norm(task.jacobian @ result.dq - scale * task.twist) <= 1e-8 * np.linalg.norm(task.twist)


@pytest.mark.parametrize("backend", BACKENDS)
def test_speed_limit_below_the_floor_uses_slack(paper_model, rng, backend):
    task = random_task(paper_model, rng, speed=0.3)
    result = _run(task, backend=backend, dq_max=0.5 * V_S)
    assert result.status is Status.DEGRADED
    assert result.details.stage in ("slack", "relaxed")
    assert any(s > 0 for s in result.details.slack)
    assert np.all(np.abs(result.dq) <= 0.5 * V_S * (1 + 1e-9))


@pytest.mark.parametrize("backend", BACKENDS)
def test_singular_jacobian_relaxes_the_equality_and_reports_degraded(paper_model, rng, backend):
    task = singular_task(paper_model, rng)
    result = _run(task, backend=backend)
    assert result.status is Status.DEGRADED
    assert result.details.stage == "relaxed"
    assert np.all(np.isfinite(result.dq)) and result.details.verified
    assert result.details.task_slack_norm > 0.0
    assert np.linalg.norm(result.dq) < 10.0  # bounded by the task-slack weight, not blown up
    if backend == "nullspace":
        assert result.details.fallbacks[0].backend == "nullspace"
        assert result.details.backend != "nullspace"


@pytest.mark.parametrize("backend", BACKENDS)
@settings(max_examples=60, deadline=None)
@given(seed=seeds, scale=st.sampled_from([0.0, 1e-12, 1e-6, 1.0, 1e3]), now=st.sampled_from([0.0, 1e-9, 1.0, 1e3]))
def test_never_nan_or_inf(paper_model, backend, seed, scale, now):
    rng = np.random.default_rng(seed)
    jacobian = paper_model.generalized_jacobian(paper_model.configuration(rng.uniform(-np.pi, np.pi, 7)))
    twist = rng.normal(size=6) * scale
    result = resolve(make_resolver("qp", QpParameters.keep_signs(backend=backend)), jacobian, twist, rng.normal(size=7) * now, V_S)
    assert np.all(np.isfinite(result.dq))
    assert result.status is not Status.FAILED
    assert np.isfinite(result.details.objective)


@pytest.mark.parametrize("backend", ["osqp", "proxsuite"])
def test_persistent_solvers_are_per_thread(paper_model, backend):
    """Two threads resolving different tasks at once get the same answers as one thread alone."""
    rng = np.random.default_rng(77)
    tasks = [random_task(paper_model, rng, speed=10.0) for _ in range(40)]
    resolver = make_resolver("qp", QpParameters.keep_signs(backend=backend))
    serial = [resolver.resolve(t).dq for t in tasks]
    outputs: dict[int, list] = {0: [], 1: []}

    def work(k):
        for i, t in enumerate(tasks):
            if i % 2 == k:
                outputs[k].append((i, resolver.resolve(t).dq))

    threads = [threading.Thread(target=work, args=(k,)) for k in (0, 1)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    for k in (0, 1):
        for i, dq in outputs[k]:
            np.testing.assert_allclose(dq, serial[i], atol=1e-9)


POSITION = slice(0, 3)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("speed", [1.0, 30.0, 1000.0])
def test_position_task_four_dimensional_null_space(paper_model, backend, speed):
    """The 3-D position task (k = 4): exact penalty and floors through the resolver, every backend."""
    rng = np.random.default_rng(int(speed) + 3)
    for _ in range(5):
        task, dq_star, sigma = feasible_task(paper_model, rng, speed, rows=POSITION)
        result = _run(task, backend=backend, dq_max=10 * float(np.abs(dq_star).max()))
        assert result.details.stage == "hard" and result.details.slack == [0.0] * 7
        assert np.all(sigma * result.dq >= V_S * 1.01 * (1 - 1e-6))
        assert result.diagnostics.task_residual <= 1e-8
        problem = SlackQp.from_task(task, QpParameters.keep_signs())
        assert result.details.objective <= problem.objective(dq_star / V_S) + 1e-9


def _leaves(value):
    if dataclasses.is_dataclass(value):
        for f in dataclasses.fields(value):
            yield from _leaves(getattr(value, f.name))
    elif isinstance(value, list):
        for item in value:
            yield from _leaves(item)
    else:
        yield value


def test_details_are_plain_json(paper_model, rng):
    """The service writes the details dataclass with orjson as it is: plain Python values only."""
    import json

    import orjson

    for backend in BACKENDS:
        result = _run(random_task(paper_model, rng, 3.0), backend=backend)
        assert {type(v) for v in _leaves(result.details)} <= {int, float, str, bool}, backend
        decoded = json.loads(orjson.dumps(result.details))
        assert decoded == dataclasses.asdict(result.details)
        assert isinstance(decoded["iterations"], int) and isinstance(decoded["verified"], bool)


@settings(max_examples=100, deadline=None)
@given(seed=seeds, log_speed=st.floats(0.0, 3.0), feasible=st.booleans(), limit=st.sampled_from([None, 0.5, 3.0]),
       policy=st.sampled_from(["keep"]), continuity=st.sampled_from([0.0, 0.3, 1.0, 10.0]),
       weights=st.sampled_from([(1e3, 1.0), (1.0, 5.0), (1e6, 1e-3)]))
def test_fast_lane_gives_the_general_paths_answer(paper_model, seed, log_speed, feasible, limit, policy, continuity,
                                                  weights):
    """The resolver's fast lane (1-D kernel, nullspace first) against the general staged path,
    which runs when BACKENDS["nullspace"] is not the original function."""
    from unittest import mock

    from solvers.resolvers.qp.backends.nullspace import solve_nullspace

    rng = np.random.default_rng(seed)
    speed = 10**log_speed
    task = feasible_task(paper_model, rng, speed)[0] if feasible else random_task(paper_model, rng, speed)
    dq_max = None if limit is None else limit * speed * V_S
    parameters = QpParameters.keep_signs(sign_policy=policy, continuity_weight=continuity,
                                         advanced=AdvancedQp(slack_linear_weight=weights[0],
                                                             slack_quadratic_weight=weights[1]))
    task = speed_limited(task, dq_max)
    fast = make_resolver("qp", parameters).resolve(task)
    with mock.patch.dict(REGISTRY, {"nullspace": lambda *args: solve_nullspace(*args)}):
        general = make_resolver("qp", parameters).resolve(task)
    np.testing.assert_allclose(fast.dq, general.dq, rtol=0, atol=1e-12)
    assert fast.status == general.status and fast.notes == general.notes
    for key in ("backend", "stage", "signs", "fallbacks", "verified", "floor"):
        assert getattr(fast.details, key) == getattr(general.details, key), key
    # the fast lane works in rad/s, the general path in units of v_s: equal up to rounding
    np.testing.assert_allclose(fast.details.slack, general.details.slack, rtol=1e-12, atol=1e-15)
    assert [s > 0 for s in fast.details.slack] == [s > 0 for s in general.details.slack]
    assert all(type(s) is float for s in fast.details.slack) and type(fast.details.objective) is float
    assert fast.details.objective == pytest.approx(general.details.objective, rel=1e-12, abs=1e-12)


def test_fast_lane_is_taken_for_the_paper_task_and_not_otherwise(paper_model, rng):
    from solvers.resolvers.qp.resolver import QpResolver

    resolver = QpResolver(QpParameters.keep_signs())
    answers = [_lane_of(feasible_task(paper_model, rng, 10.0)[0]) for _ in range(5)]
    assert {a.details.stage for a in answers} == {"hard"}
    assert {a.details.solver_status for a in answers} == {"closed_form"}
    position = random_task(paper_model, rng, 10.0, rows=slice(0, 3))  # 4-D kernel: general path
    assert _lane_of(position) is None
    assert resolver.resolve(position).details.solver_status == "reduced_daqp"


@pytest.mark.parametrize("policy", ["keep"])
@settings(max_examples=40, deadline=None)
@given(seed=seeds, log_speed=st.floats(-1.0, 3.0))
def test_fast_lane_signs_are_the_policys(paper_model, policy, seed, log_speed):
    """The fast lane reads the keep signs inline (not through choose_signs): they must agree,
    including joints exactly at +-v_s and J^+ x_dot ~ 0."""
    from solvers.resolvers.qp import choose_signs

    rng = np.random.default_rng(seed)
    task = random_task(paper_model, rng, 10**log_speed)
    assume(not task.pinv.damped)  # a near-singular J* (a random pose can be one) never takes the fast lane
    dq_now = task.dq_now.copy()
    dq_now[:3] = [V_S, -V_S, 0.0]  # at the band's edges, and inside it
    twist = task.twist * (0.0 if seed % 3 == 0 else 1.0)  # J^+ x_dot = 0: the +1 default
    result = _run(VelocityTask(task.jacobian, twist, dq_now, V_S), sign_policy=policy)
    assert result.details.backend == "nullspace" and result.details.solver_status == "closed_form"
    expected = choose_signs(policy, dq_now, np.linalg.pinv(task.jacobian) @ twist, V_S)
    assert result.details.signs == expected.astype(int).tolist()


def test_a_wrong_fast_lane_answer_is_caught_by_its_verification(paper_model, rng, monkeypatch):
    """The lane checks its own answer: a wrong z (1 rad/s along the kernel breaks some floor; NaN
    breaks everything) fails the check of line_answer, the same compiled check the fused
    fast_lane runs; and when the lane gives no answer the general path answers, correctly."""
    from solvers.resolvers.qp import lanes, line

    parameters = QpParameters.keep_signs()
    for delta in (-1.0, float("nan")):
        for _ in range(5):
            task = feasible_task(paper_model, rng, 10.0)[0]
            common = (task.pinv.null_vector, task.particular, task.dq_now)
            constraints = QpConstraints.for_task(task, parameters)
            stage, z, signs = line.solve_line(*common, None, V_S, constraints, parameters)
            right = line.line_answer(task.jacobian, task.twist, *common, signs, stage, z, V_S, constraints, parameters)
            assert right is not None
            fused = line.fast_lane(task.jacobian, task.twist, *common, V_S, constraints, parameters)
            assert fused[0] is stage and np.array_equal(fused[1], right[0]) and fused[2] == right[1]
            assert line.line_answer(task.jacobian, task.twist, *common, signs, stage, z + delta, V_S, constraints,
                                    parameters) is None
    monkeypatch.setattr(lanes, "fast_lane", lambda *args, **kwargs: None)
    for _ in range(5):
        task = feasible_task(paper_model, rng, 10.0)[0]
        assert _lane_of(task) is None
        result = _run(task)
        assert result.details.backend == "nullspace" and result.details.stage == "hard"
        assert result.details.slack == [0.0] * 7 and result.status is Status.OK
        assert np.all(np.abs(result.dq) >= V_S) and result.diagnostics.task_residual <= 1e-8
    monkeypatch.undo()
    task = feasible_task(paper_model, rng, 10.0)[0]
    assert _lane_of(task) is not None


def _lane_of(task):
    """The keep-signs qp's null-space lanes' answer for ``task`` (None where the general path answers)."""
    from solvers.resolvers.qp.lanes import NullSpaceLanes

    parameters = QpParameters.keep_signs()
    return NullSpaceLanes(parameters).answer(task, QpConstraints.for_task(task, parameters))


def _fast_lane_against_generic(task, **common) -> str | None:
    """The fast lane against DAQP on the full standard form (no null-space code involved): same
    stage, same theta_dot and slack to the backends' agreement tolerance (1e-7 rad/s). Returns the
    stage compared, or None when not comparable (relaxed stage: not the fast lane's; DAQP missed)."""
    fast = _run(task, **common)
    generic = _run(task, backend="daqp", fallbacks=(), **common)
    assert fast.details.verified and generic.details.verified
    if generic.details.backend != "daqp" or fast.details.solver_status != "closed_form":
        return None
    assert fast.details.stage == generic.details.stage
    np.testing.assert_allclose(fast.dq, generic.dq, rtol=0, atol=1e-7)
    np.testing.assert_allclose(fast.details.slack, generic.details.slack, rtol=0, atol=1e-7)
    assert fast.details.objective <= generic.details.objective + 1e-7 * (1 + abs(generic.details.objective))
    return fast.details.stage


@settings(max_examples=100, deadline=None)
@given(seed=seeds, log_speed=st.floats(0.0, 3.0), feasible=st.booleans(), limit=st.sampled_from([None, 0.5, 3.0]),
       policy=st.sampled_from(["keep", "interval"]), continuity=st.sampled_from([0.0, 0.3, 1.0, 10.0]))
def test_fast_lane_matches_the_generic_qp_solver(paper_model, seed, log_speed, feasible, limit, policy, continuity):
    rng = np.random.default_rng(seed)
    speed = 10**log_speed
    task = feasible_task(paper_model, rng, speed)[0] if feasible else random_task(paper_model, rng, speed)
    dq_max = None if limit is None else limit * speed * V_S
    _fast_lane_against_generic(task, dq_max=dq_max, sign_policy=policy, continuity_weight=continuity)


def test_fast_lane_comparison_covers_both_stages(paper_model, rng):
    """The comparison above is not vacuous: without a speed limit it runs on every task."""
    stages = [_fast_lane_against_generic(feasible_task(paper_model, rng, 10.0)[0] if i % 2
                                         else random_task(paper_model, rng, 10.0)) for i in range(20)]
    assert None not in stages and set(stages) == {"hard", "slack"}
