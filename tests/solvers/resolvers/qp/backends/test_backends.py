"""Every backend solves the same stage to the same answer (1e-7 rad/s), with the same layout."""

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from solvers.resolvers.qp import BACKENDS, QpParameters, QpSolution, SlackQp, SolverSettings, Stage
from solvers.resolvers.qp.backends.nullspace import first_feasible_stage

from ..cases import GENERIC, V_S, feasible_task, random_task, speed_limited

AGREEMENT = 1e-7  # rad/s


def _solve_all(problem, stage):
    return {name: BACKENDS[name](problem, stage, SolverSettings()) for name in BACKENDS}


def _assert_agree(solutions, problem, layout):
    found = {name: sol for name, sol in solutions.items() if sol.found}
    assert "daqp" in found  # the active-set reference always answers these
    reference = found["daqp"].x[layout.u] * V_S
    for name, sol in found.items():
        assert isinstance(sol, QpSolution) and sol.x.shape == (layout.size,)
        np.testing.assert_allclose(sol.x[layout.u] * V_S, reference, atol=AGREEMENT, rtol=0, err_msg=name)
    return found


@settings(max_examples=150, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), log_speed=st.floats(0.0, 3.0), feasible=st.booleans())
def test_backends_agree_on_the_first_feasible_stage(paper_model, seed, log_speed, feasible):
    rng = np.random.default_rng(seed)
    speed = 10**log_speed
    task = feasible_task(paper_model, rng, speed)[0] if feasible else random_task(paper_model, rng, speed)
    assume(not task.pinv.damped)  # near-singular: relaxed stage, not reducible (tested elsewhere)
    problem = SlackQp.from_task(task, QpParameters.keep_signs())
    stage = first_feasible_stage(problem)
    found = _assert_agree(_solve_all(problem, stage), problem, problem.layout(stage))
    assert {"nullspace", "daqp"} <= set(found)


def test_first_order_backends_answer_most_stages(paper_model):
    """OSQP (ADMM) and ProxQP (proximal ALM) are allowed to miss, not to be wrong; count the misses."""
    rng = np.random.default_rng(2026)
    answered = {"proxsuite": 0, "osqp": 0}
    total = 60
    for i in range(total):
        speed = 10 ** rng.uniform(0.0, 3.0)
        task = feasible_task(paper_model, rng, speed)[0] if i % 2 else random_task(paper_model, rng, speed)
        problem = SlackQp.from_task(task, QpParameters.keep_signs())
        stage = first_feasible_stage(problem)
        found = _assert_agree(_solve_all(problem, stage), problem, problem.layout(stage))
        for name in answered:
            answered[name] += name in found
    assert answered["proxsuite"] >= 0.9 * total and answered["osqp"] >= 0.9 * total, answered


@pytest.mark.parametrize("stage", [Stage.SLACK, Stage.RELAXED])
def test_backends_agree_on_slack_and_relaxed_stages(paper_model, rng, stage):
    for _ in range(10):
        problem = SlackQp.from_task(speed_limited(random_task(paper_model, rng, 10.0), 0.2), QpParameters.keep_signs())
        solutions = _solve_all(problem, stage)
        layout = problem.layout(stage)
        found = _assert_agree(solutions, problem, layout)
        assert set(GENERIC) <= set(found)
        if stage is Stage.SLACK:
            for sol in found.values():
                np.testing.assert_allclose(sol.x[layout.s] * V_S, found["daqp"].x[layout.s] * V_S, atol=AGREEMENT)


def test_generic_backends_report_a_known_infeasible_hard_stage(paper_model, rng):
    """Random signs at 1x v_s: the 1-D null space cannot lift seven joints; all backends agree."""
    checked = 0
    for _ in range(20):
        problem = SlackQp.from_task(random_task(paper_model, rng, 1.0), QpParameters.keep_signs())
        if first_feasible_stage(problem) is not Stage.SLACK:
            continue
        for name in ("nullspace", "daqp", "osqp"):
            solution = BACKENDS[name](problem, Stage.HARD, SolverSettings())
            assert not solution.found and solution.infeasible, name
        checked += 1
    assert checked > 5


def test_speed_limit_below_the_floor_is_infeasible_without_calling_a_solver(paper_model, rng):
    problem = SlackQp.from_task(speed_limited(random_task(paper_model, rng, 1.0), 0.5 * V_S), QpParameters.keep_signs())
    for name in GENERIC:
        solution = BACKENDS[name](problem, Stage.HARD, SolverSettings())
        assert solution.infeasible and solution.status == "infeasible bounds"


def test_daqp_duals_satisfy_stationarity(paper_model, rng):
    """The solver's own multipliers close the KKT system of the standard form (sign convention)."""
    problem = SlackQp.from_task(random_task(paper_model, rng, 10.0), QpParameters.keep_signs())
    qp = problem.standard_form(Stage.SLACK)
    sol = BACKENDS["daqp"](problem, Stage.SLACK, SolverSettings())
    gradient = qp.P @ sol.x + qp.q
    np.testing.assert_allclose(gradient + qp.A.T @ sol.y + qp.G.T @ sol.z + sol.z_box, 0.0, atol=1e-8)
