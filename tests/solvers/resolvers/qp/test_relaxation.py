"""Bounded task relaxation: the relaxed theta_dot is the bounded least squares' optimum (KKT
conditions checked), clears every joint within the tolerance and the boxes; a resolver with a
tolerance relaxes exactly where no band-free theta_dot meets the task, never beyond the
tolerance, and a relaxed simulation returns to the task without a velocity jump."""

from __future__ import annotations

import numpy as np
import pytest

from solvers.band import line_intervals
from solvers.linalg import minimum_norm_solution
from solvers.resolvers import ParameterError, Status, make_resolver, resolve
from solvers.resolvers.qp import QpParameters, QpResolver

from .cases import speed_box
from solvers.resolvers.qp.relaxation import PULL, relaxed_velocity, returning_velocity

V_S = 3.5e-3


def _infeasible_states(rng, count, floor, limit):
    """Random 6x7 tasks with no band-free theta_dot on the solution line (within |theta_dot| <= limit)."""
    found = []
    while len(found) < count:
        jacobian = rng.normal(size=(6, 7))
        twist = rng.normal(size=6) * 2e-3
        pinv, particular = minimum_norm_solution(jacobian, twist)
        if not line_intervals(pinv.null_vector, particular, floor, limit).feasible:
            found.append((jacobian, twist, pinv, particular))
    return found


def _kkt_holds(matrix, target, x, lo, hi, tolerance=1e-7):
    """x minimises |A x - b|^2 over lo <= x <= hi: the gradient vanishes where x is inside, points
    inwards (>= 0 at the lower bound, <= 0 at the upper) where it is on a bound."""
    gradient = matrix.T @ (matrix @ x - target)
    scale = tolerance * max(1.0, float(np.abs(matrix.T @ target).max()))
    at_lo = x <= lo + 1e-12
    at_hi = x >= hi - 1e-12
    inside = ~(at_lo | at_hi)
    return (np.all(np.abs(gradient[inside]) <= scale) and np.all(gradient[at_lo & ~at_hi] >= -scale)
            and np.all(gradient[at_hi & ~at_lo] <= scale))


@pytest.mark.parametrize("seed", range(4))
def test_relaxed_velocity_is_the_bounded_least_squares_optimum(seed):
    rng = np.random.default_rng(seed)
    floor, limit = 1.5 * V_S, 0.05
    for jacobian, twist, pinv, particular in _infeasible_states(rng, 5, floor, limit):
        exact = particular
        current = exact + rng.normal(size=7) * 1e-3
        lower, upper = np.full(7, -limit), np.full(7, limit)
        found = relaxed_velocity(jacobian, twist, exact, current, lower, upper, floor, np.inf, 1.0)
        assert found is not None
        dq, error = found
        assert np.all(np.abs(dq) >= floor * (1 - 1e-9)) and np.all(np.abs(dq) <= limit * (1 + 1e-12))
        assert error == pytest.approx(np.linalg.norm(jacobian @ dq - twist))
        # optimal for its own sign pattern: the KKT conditions of the stacked least squares
        signs = np.where(dq > 0, 1.0, -1.0)
        lo = np.where(signs > 0, floor, lower)
        hi = np.where(signs > 0, upper, -floor)
        matrix = np.vstack([jacobian, PULL * np.eye(7)])
        target = np.concatenate([twist, PULL * exact])
        assert _kkt_holds(matrix, target, dq, lo, hi)
        # and the least task error of every pattern tried is not below it by more than rounding
        tight = relaxed_velocity(jacobian, twist, exact, current, lower, upper, floor, np.inf, error * (1 - 1e-6))
        assert tight is None


def test_relaxed_velocity_keeps_the_slew_bound_and_refuses_beyond_the_tolerance():
    rng = np.random.default_rng(7)
    floor, limit, reach = 1.5 * V_S, 0.05, 4e-3
    jacobian, twist, pinv, particular = _infeasible_states(rng, 1, floor, limit)[0]
    current = particular.copy()
    lower, upper = np.full(7, -limit), np.full(7, limit)
    found = relaxed_velocity(jacobian, twist, particular, current, lower, upper, floor, reach, 1.0)
    if found is not None:
        assert np.all(np.abs(found[0] - current) <= reach * (1 + 1e-12))
    assert relaxed_velocity(jacobian, twist, particular, current, lower, upper, floor, np.inf, 1e-12) is None


def test_returning_velocity_moves_towards_the_task_within_the_slew():
    rng = np.random.default_rng(3)
    jacobian = rng.normal(size=(6, 7))
    twist = rng.normal(size=6) * 2e-3
    _, exact = minimum_norm_solution(jacobian, twist)
    current = exact + rng.normal(size=7) * 5e-3  # off the task by a relaxation
    before = np.linalg.norm(jacobian @ current - twist)
    dq, error = returning_velocity(jacobian, twist, exact, current, np.full(7, -0.1), np.full(7, 0.1), 1e-3)
    assert np.all(np.abs(dq - current) <= 1e-3 * (1 + 1e-12))
    assert error < before


def test_a_resolver_with_a_tolerance_relaxes_only_where_the_exact_task_leaves_joints_in_the_band():
    rng = np.random.default_rng(5)
    parameters = QpParameters(margin=0.5)
    tolerant = QpParameters(margin=0.5, task_tolerance=0.05)
    box = speed_box(7, 0.05)
    floor = V_S * 1.5
    relaxed_count = 0
    for jacobian, twist, pinv, particular in _infeasible_states(rng, 8, floor, 0.05):
        exact = resolve(QpResolver(parameters), jacobian, twist, particular, V_S, bounds=box)
        relaxed = resolve(QpResolver(tolerant), jacobian, twist, particular, V_S, bounds=box)
        assert exact.status is Status.DEGRADED and exact.diagnostics.task_residual <= 1e-8
        if relaxed.details.stage == "relaxed":
            relaxed_count += 1
            assert relaxed.status is Status.DEGRADED
            assert 1e-8 < relaxed.diagnostics.task_residual <= 0.05
            assert relaxed.details.task_slack_norm == pytest.approx(relaxed.diagnostics.task_residual)
            assert np.all(np.abs(relaxed.dq) >= floor * (1 - 1e-6))
            assert "task_relaxed" in [note.code for note in relaxed.diagnostics.notes]
        else:  # no pattern within the tolerance: the exact answer, unchanged
            assert np.array_equal(relaxed.dq, exact.dq)
    assert relaxed_count > 0
    # where a band-free theta_dot exists, the tolerance changes nothing
    jacobian = rng.normal(size=(6, 7))
    twist = rng.normal(size=6) * 2e-2
    pinv, particular = minimum_norm_solution(jacobian, twist)
    if line_intervals(pinv.null_vector, particular, floor, 0.05).feasible:
        a = resolve(QpResolver(parameters), jacobian, twist, particular, V_S, bounds=box)
        b = resolve(QpResolver(tolerant), jacobian, twist, particular, V_S, bounds=box)
        assert np.array_equal(a.dq, b.dq)


def test_task_tolerance_is_checked():
    for bad in (0.0, -1e-3, float("nan")):
        with pytest.raises(ParameterError) as error:
            QpParameters(task_tolerance=bad)
        assert error.value.field == "task_tolerance"


def test_a_relaxed_paper_run_stays_within_its_tolerance_and_has_no_jump(paper_model):
    """The paper scenario at 0.1 s, task_tolerance 3e-3: some steps relaxed, none beyond the
    tolerance (relaxing or returning), no velocity jump, the goal reached as closely as the
    exact run, and fewer samples below v_s (measured 1.47 % against 2.18 %)."""
    from solvers.simulation import Scenario, simulate

    scenario = Scenario(control_period=0.1)
    tolerance = 3e-3
    exact = simulate(paper_model, scenario, make_resolver("qp", QpParameters())).summary
    result = simulate(paper_model, scenario, make_resolver("qp", QpParameters(task_tolerance=tolerance)))
    residual = result.series["task_residual"]
    assert np.count_nonzero(residual > 1e-8) > 0
    assert residual.max() <= tolerance * (1 + 1e-9)
    s = result.summary
    assert s["velocity_jumps"] == 0
    assert s["final_position_error"] <= 2 * exact["final_position_error"]
    assert s["low_speed_fraction"] < exact["low_speed_fraction"]


def test_on_the_servo_plant_no_command_leaves_the_tolerance(paper_model):
    """On the servo plant theta_dot_now is the measured rate, off the task by the servo's error,
    not by a relaxation: the way back to the task must not be taken there beyond the tolerance
    (it was: a 3.7e-2 task error at 0.1 s, 0.61 and 146 velocity jumps at 10 ms)."""
    from solvers.simulation import Scenario, simulate

    tolerance = 3e-3
    for period in (0.1, 0.01):
        scenario = Scenario(control_period=period, plant="servo")
        result = simulate(paper_model, scenario, make_resolver("qp", QpParameters(task_tolerance=tolerance)))
        assert result.series["task_residual"].max() <= tolerance * (1 + 1e-9)
        assert result.summary["final_position_error"] < 1e-3
