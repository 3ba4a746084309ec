"""Random states of the paper arm for the QP tests, and an independent KKT check.

Nothing here calls the resolver's own problem assembly: the KKT check is written from the slack
QP's formulation in docs/qp.md (objective, equality, floors, slack, speed limit) with numpy/scipy only.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import lsq_linear

from solvers.limits import velocity_bounds
from solvers.resolvers import VelocityTask
from solvers.robot import JointLimits
from tests.conftest import PAPER_Q0

V_S = np.deg2rad(0.2)  # the paper's Stribeck velocity, 3.4907e-3 rad/s
BACKENDS = ("nullspace", "daqp", "proxsuite", "osqp")
GENERIC = ("daqp", "proxsuite", "osqp")


def random_jacobian(model, rng, spread: float = 0.5) -> np.ndarray:
    q = PAPER_Q0 + rng.normal(size=model.dof) * spread
    return model.generalized_jacobian(model.configuration(q))


def random_task(model, rng, speed: float, rows=slice(None)) -> VelocityTask:
    """J* at a random pose, a random twist whose J^+ x_dot is ~speed * v_s per joint, random dq_now."""
    jacobian = random_jacobian(model, rng)[rows]
    direction = rng.normal(size=model.dof)
    twist = jacobian @ direction
    twist *= speed * V_S * np.sqrt(model.dof) / np.linalg.norm(np.linalg.pinv(jacobian) @ twist)
    dq_now = rng.normal(size=model.dof) * speed * V_S
    return VelocityTask(jacobian, twist, dq_now, V_S)


def speed_box(n: int, dq_max: float):
    """The joint limits' box of a joint speed limit |theta_dot_i| <= dq_max alone (rad/s, no
    position limits), for ``n`` joints."""
    inf = float("inf")
    return velocity_bounds(JointLimits((-inf,) * n, (inf,) * n, (dq_max,) * n, (inf,) * n, (inf,) * n), np.zeros(n))


def speed_limited(task: VelocityTask, dq_max: float | None) -> VelocityTask:
    """``task`` with the joint speed limit |theta_dot_i| <= dq_max (rad/s) as its joint-limit box;
    None: unchanged."""
    if dq_max is None:
        return task
    return VelocityTask(task.jacobian, task.twist, task.dq_now, task.stribeck_velocity, task.period,
                        speed_box(task.dof, dq_max))


def feasible_task(model, rng, speed: float, margin: float = 0.01, rows=slice(None)):
    """A task with a known zero-slack solution dq* for the ``keep`` signs.

    dq* has every |dq*_i| >= v_s (1 + margin) (some joints right at that floor, the others at about
    ``speed`` v_s); x_dot = J dq*; dq_now has dq*'s signs and |dq_now_i| >= v_s, so ``keep``
    picks sigma = sign(dq*). Returns (task, dq*, sigma).
    """
    n = model.dof
    jacobian = random_jacobian(model, rng)[rows]
    sigma = rng.choice([-1.0, 1.0], size=n)
    floor = V_S * (1.0 + margin) * (1.0 + 1e-3)
    magnitude = speed * V_S * rng.uniform(1.0, 3.0, size=n)
    near_floor = rng.random(n) < 0.4
    magnitude = np.maximum(np.where(near_floor, floor, magnitude), floor)
    dq_star = sigma * magnitude
    dq_now = sigma * np.maximum(np.abs(dq_star) * rng.uniform(0.5, 1.5, size=n), V_S * 1.01)
    return VelocityTask(jacobian, jacobian @ dq_star, dq_now, V_S), dq_star, sigma


def singular_task(model, rng) -> VelocityTask:
    """Two identical joint columns and a twist outside the range of J: rank 5, J u = x_dot infeasible."""
    jacobian = model.generalized_jacobian(model.configuration(np.zeros(model.dof)))
    u, sigma, vt = np.linalg.svd(jacobian)
    sigma[-1] = 0.0
    singular = (u[:, :6] * sigma) @ vt[:6]
    twist = singular @ rng.normal(size=model.dof) * 0.01 + u[:, 5] * 0.01
    return VelocityTask(singular, twist, rng.normal(size=model.dof) * 0.01, V_S)


def kkt_violations(task: VelocityTask, parameters, signs, dq, slack, hard: bool, tol: float = 1e-6) -> list[str]:
    """Independent KKT check of (dq, slack) for the slack QP of docs/qp.md (scaled by v_s).

    ``hard``: the floors were hard constraints (no slack variables; floor multipliers >= 0).
    Stationarity is checked by finding multipliers with the right signs (equality: free; floor:
    [0, w_1] where the slack is zero, w_1 + w_2 s_i where it is positive, 0 where the floor is
    inactive; speed limit: >= 0 where active) by bounded least squares; complementary slackness
    by requiring a positive slack only on an active floor; primal feasibility directly. The box
    is the task's joint-limit bounds (none: unbounded).
    """
    p = parameters
    v_s = task.stribeck_velocity
    J = task.jacobian
    u, s = dq / v_s, slack / v_s
    u_ref = np.linalg.pinv(J) @ task.twist / v_s
    u_now = task.dq_now / v_s
    b = 1.0 + p.margin
    problems = []
    # primal feasibility
    if np.linalg.norm(J @ u - task.twist / v_s) > tol:
        problems.append("equality")
    gap = signs * u + s - b
    if np.any(gap < -tol) or np.any(s < -tol):
        problems.append("floor/slack feasibility")
    box = task.bounds
    lower_u = np.full(len(u), -np.inf) if box is None else box.lower / v_s
    upper_u = np.full(len(u), np.inf) if box is None else box.upper / v_s
    if np.any(u > upper_u + tol) or np.any(u < lower_u - tol):
        problems.append("speed limit")
    # complementary slackness: positive slack only where the floor is active
    if np.any((s > tol) & (gap > tol)):
        problems.append("slack positive on an inactive floor")
    # stationarity: g = J^T lambda + sum sigma_i mu_i e_i - sum kappa_i e_i (box)
    g = (u - u_ref) + p.continuity_weight * (u - u_now)
    active = gap <= tol
    weights = p.advanced
    known = np.where(s > tol, weights.slack_linear_weight + weights.slack_quadratic_weight * s, 0.0)
    free_floor = active & (s <= tol)
    columns, lower, upper = [J.T], [np.full(J.shape[0], -np.inf)], [np.full(J.shape[0], np.inf)]
    idx = np.flatnonzero(free_floor)
    columns.append(np.eye(len(u))[:, idx] * signs[idx])
    lower.append(np.zeros(idx.size))
    upper.append(np.full(idx.size, np.inf if hard else weights.slack_linear_weight))
    if box is not None:
        top = np.flatnonzero(u >= upper_u - tol)
        bottom = np.flatnonzero(u <= lower_u + tol)
        columns += [-np.eye(len(u))[:, top], np.eye(len(u))[:, bottom]]
        lower += [np.zeros(top.size), np.zeros(bottom.size)]
        upper += [np.full(top.size, np.inf), np.full(bottom.size, np.inf)]
    matrix = np.hstack(columns)
    rhs = g - signs * known
    fit = lsq_linear(matrix, rhs, bounds=(np.concatenate(lower), np.concatenate(upper)), tol=1e-14, lsmr_tol="auto")
    stationarity = np.linalg.norm(matrix @ fit.x - rhs)
    if stationarity > tol * (1.0 + np.linalg.norm(g)):
        problems.append(f"stationarity residual {stationarity:.3g}")
    return problems
