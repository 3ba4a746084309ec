"""The QP's constraints have one description (solvers/resolvers/qp/constraints.py) that every lane
and backend reads: a velocity bound added there reaches the closed form, the interval lane, the
null-space backend, the generic solvers and the verification alike; and the slew bound holds on
the generic backends as in the lanes.

Checked against the constraint itself (|theta_dot_j| within the added bound, |theta_dot_i -
theta_dot_now,i| within a_max h) and the task equation J theta_dot = x_dot, not against another
lane's numbers.
"""

from __future__ import annotations

import numpy as np
import pytest

from solvers.resolvers import Status, VelocityTask
from solvers.resolvers.qp import QpParameters, SlackQp, SolverSettings, Stage
from solvers.resolvers.qp import constraints as qp_constraints
from solvers.resolvers.qp.backends.nullspace import solve_nullspace
from solvers.resolvers.qp.resolver import QpResolver
from solvers.resolvers.qp.verify import violations

from .cases import GENERIC, V_S, random_task

#: The lanes and backends a constraint must reach: (label, parameters).
ROUTES = [
    ("closed form (keep)", QpParameters.keep_signs()),
    ("interval lane", QpParameters()),
    *[(backend, QpParameters(backend=backend, fallbacks=())) for backend in GENERIC],
]
CAPPED_JOINT = 3


def _capped_task(model, rng) -> tuple[VelocityTask, float]:
    """A task whose unbounded answers move ``CAPPED_JOINT`` fast, and a cap well below that speed
    (above the floor, so the cap leaves the joint a clear side)."""
    while True:
        task = random_task(model, rng, 20.0)
        speeds = [abs(QpResolver(parameters).resolve(task).dq[CAPPED_JOINT]) for _, parameters in ROUTES]
        cap = 0.5 * min(speeds)
        if cap > 4.0 * V_S and abs(task.pinv.null_vector[CAPPED_JOINT]) > 0.1:
            return task, cap


def _cap_at(cap: float):
    def speed_cap(task, parameters):
        """A toy per-joint velocity bound: |theta_dot_3| <= cap (rad/s)."""
        lower, upper = np.full(task.dof, -np.inf), np.full(task.dof, np.inf)
        lower[CAPPED_JOINT], upper[CAPPED_JOINT] = -cap, cap
        return lower, upper

    return speed_cap


@pytest.mark.parametrize("seed", range(4))
def test_a_velocity_bound_added_to_the_constraints_changes_every_lanes_answer(paper_model, seed, monkeypatch):
    rng = np.random.default_rng(seed)
    task, cap = _capped_task(paper_model, rng)
    before = {label: QpResolver(parameters).resolve(task) for label, parameters in ROUTES}
    assert all(abs(r.dq[CAPPED_JOINT]) > cap * 1.5 for r in before.values())  # the bound will bind
    monkeypatch.setattr(qp_constraints, "VELOCITY_BOUNDS", [*qp_constraints.VELOCITY_BOUNDS, _cap_at(cap)])
    for label, parameters in ROUTES:
        result = QpResolver(parameters).resolve(task)
        assert result.status is not Status.FAILED, label
        assert result.details.backend != "pinv", (label, result.notes)
        assert abs(result.dq[CAPPED_JOINT]) <= cap * (1 + 1e-6), (label, result.dq[CAPPED_JOINT], cap)
        assert np.linalg.norm(task.jacobian @ result.dq - task.twist) <= 1e-8, label
        assert not np.allclose(result.dq, before[label].dq), label
    # the null-space backend's general path (a stage at a time) and the verification read it too
    problem = SlackQp.from_task(task, QpParameters.keep_signs())
    solution = solve_nullspace(problem, Stage.SLACK, SolverSettings())
    dq = solution.x[:7] * V_S
    assert solution.found and abs(dq[CAPPED_JOINT]) <= cap * (1 + 1e-6)
    unbounded = before["closed form (keep)"]
    slack = np.array(unbounded.details.slack)
    assert any("joint limits at joints [3]" in reason for reason in violations(problem, Stage.SLACK, unbounded.dq, slack))


def _slewing_task(model, rng, period: float, accel: float) -> VelocityTask:
    """A task with theta_dot_now on the task's line but far from where the floors want it, so an
    unbounded answer jumps by more than a_max h."""
    task = random_task(model, rng, 20.0)
    normal = task.pinv.null_vector
    now = task.particular + 3.0 * accel * period * normal  # on the line, 3 reaches from p
    return VelocityTask(task.jacobian, task.twist, now, V_S, period)


@pytest.mark.parametrize("backend", ["nullspace", *GENERIC])
def test_the_slew_bound_holds_on_every_backend(paper_model, backend):
    """With a period and max_acceleration, every backend's answer moves each joint by at most
    a_max h from theta_dot_now (theta_dot_now on the task's line, so the bound is not the
    fallback of a moving task); without a period none of them is held to it."""
    rng = np.random.default_rng(11)
    period, accel = 0.1, 0.05
    reach = accel * period
    parameters = QpParameters(backend=backend, fallbacks=(), sign_policy="keep", max_acceleration=accel)
    jumps = []
    for _ in range(12):
        task = _slewing_task(paper_model, rng, period, accel)
        result = QpResolver(parameters).resolve(task)
        assert result.details.backend == backend, result.notes
        assert np.max(np.abs(result.dq - task.dq_now)) <= reach * (1 + 1e-6) + 1e-9
        assert np.linalg.norm(task.jacobian @ result.dq - task.twist) <= 1e-8
        free = VelocityTask(task.jacobian, task.twist, task.dq_now, V_S)  # no period: no slew bound
        jumps.append(np.max(np.abs(QpResolver(parameters).resolve(free).dq - task.dq_now)))
    assert max(jumps) > 2.0 * reach  # the bound is what held them


@pytest.mark.parametrize("seed", range(3))
def test_the_compiled_window_is_the_reference(seed):
    """``_native.line_window`` (what QpConstraints.window calls) gives :func:`constraints.line_window`'s
    interval on random lines: boxes with unbounded and asymmetric joints, a joint the null space
    does not move (inside its bounds and outside them: no z), theta_dot_now on and off the line,
    reaches from tiny to none; equal up to the rounding of z_now's sum (the reference sums exactly)."""
    rng = np.random.default_rng(seed)
    kinds = {"box empty": 0, "slew within box": 0, "box wins": 0, "no slew": 0}
    for trial in range(400):
        normal = rng.normal(size=7)
        still = trial % 5 == 0
        if still:
            normal[2] = 0.0
        normal /= np.linalg.norm(normal)
        particular = rng.normal(size=7) * 0.02
        particular -= normal * (normal @ particular)
        current = particular + rng.normal() * normal + rng.normal(size=7) * (0.0 if trial % 2 else 0.005)
        lower, upper = -rng.uniform(0.005, 0.1, 7), rng.uniform(0.005, 0.1, 7)
        lower[rng.random(7) < 0.2] = -np.inf
        upper[rng.random(7) < 0.2] = np.inf
        if still and trial % 10 == 0:
            lower[2] = particular[2] + 0.01  # the still joint outside its bounds: no z at all
        reach = [np.inf, 1e-4, 5e-3, 0.5][trial % 4]
        boxed = trial % 7 != 0
        box = (lower.tolist(), upper.tolist()) if boxed else (None, None)
        expected = qp_constraints.line_window(normal.tolist(), particular.tolist(), current.tolist(), *box, reach)
        got = _native_window(normal, particular, current, lower if boxed else None, upper if boxed else None, reach)
        assert got == pytest.approx(expected, rel=1e-12, abs=1e-15), (trial, got, expected)
        kinds["box empty" if expected[0] > expected[1] else "no slew" if np.isinf(reach)
              else "box wins" if expected[0] == expected[1] else "slew within box"] += 1
    assert all(count > 0 for count in kinds.values()), kinds


def _native_window(normal, particular, current, lower, upper, reach):
    from solvers import _native

    return _native.line_window(normal, particular, current, lower, upper, reach)
