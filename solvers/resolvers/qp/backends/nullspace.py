"""The specialised path: eliminate the task equality through the null space of J.

With J full row rank (not damped), every solution of J u = x_dot / v_s is

    u = u_ref + N z,      u_ref = J^+ x_dot / v_s,   N (n, k) an orthonormal basis of ker J,

and since u_ref is orthogonal to ker J the objective becomes, up to a constant,

    1/2 a |z|^2 - c^T z  (+ w_1 sum(s) + 1/2 w_2 |s|^2),   a = 1 + w_c,   c = w_c N^T (u_now - u_ref),

subject to, per joint i, the floor sigma_i (u_ref,i + N_i z) + s_i >= 1 + margin and the speed
limit |u_ref,i + N_i z| <= dq_max / v_s. For the paper's 7-joint arm and a 6-D twist k = 1 and
both stages have closed forms:

* hard: every row is an interval for the scalar z; intersect them and clip c / a into it.
* slack: f(z) is convex and piecewise quadratic with breakpoints where a slack becomes active,
  z_i = r_i / alpha_i (alpha_i = sigma_i N_i, r_i = 1 + margin - sigma_i u_ref,i); the minimum is
  the best of the stationary points of the pieces, each clipped to its piece.

For k > 1 (e.g. a 3-D position task: k = 4) the reduced QP (k, or k + n with slack, variables)
goes to DAQP. The relaxed stage keeps the equality out, so it is not reducible: this backend
reports it unsupported and the resolver hands it to the next backend.

Tested against the generic QP (tests/solvers/resolvers/qp/test_nullspace.py).
"""

from __future__ import annotations

import daqp
import numpy as np

from ..problem import SlackQp, Stage
from . import QpSolution, SolverSettings

#: |N_i| below this: the null space does not move joint i (a unit basis; rounding is ~1e-16).
STILL_JOINT = 1e-12
_INFINITY = 1e30


def _joint_bounds(problem: SlackQp, stage: Stage) -> tuple[np.ndarray, np.ndarray]:
    """Bounds lb <= u <= ub per joint: speed limit, plus the floor in the hard stage."""
    bound = np.inf if problem.bound is None else problem.bound
    lower = np.full(problem.n, -bound)
    upper = np.full(problem.n, bound)
    if stage is Stage.HARD:
        positive = problem.signs > 0
        lower = np.where(positive, np.maximum(lower, problem.floor), lower)
        upper = np.where(positive, upper, np.minimum(upper, -problem.floor))
    return lower, upper


def _interval(v: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> tuple[float, float]:
    """{z : lower_i <= v_i z <= upper_i for all i}, as (lo, hi); lo > hi when empty."""
    moving = np.abs(v) > STILL_JOINT
    if np.any(~moving & ((lower > 0.0) | (upper < 0.0))):
        return np.inf, -np.inf
    with np.errstate(divide="ignore", invalid="ignore"):
        a, b = lower / v, upper / v
    ends_lo = np.where(v > 0, a, b)[moving]
    ends_hi = np.where(v > 0, b, a)[moving]
    lo = float(ends_lo.max()) if ends_lo.size else -np.inf
    hi = float(ends_hi.min()) if ends_hi.size else np.inf
    return lo, hi


def _slack_line(v, sigma, r, a, c, w1, w2, lo, hi) -> float:
    """argmin over [lo, hi] of 1/2 a z^2 - c z + sum_i phi(r_i - alpha_i z), phi(e) = w1 e+ + w2/2 e+^2."""
    alpha = sigma * v
    moving = np.abs(alpha) > STILL_JOINT
    breaks = r[moving] / alpha[moving]
    breaks = breaks[(breaks > lo) & (breaks < hi)]
    points = np.unique(np.concatenate([[lo], breaks, [hi]]))
    left, right = points[:-1], points[1:]
    # a point inside each piece, to read which slacks are active there
    with np.errstate(invalid="ignore"):  # inf - inf in the unselected branch
        inside = np.where(np.isfinite(left) & np.isfinite(right), 0.5 * (left + right),
                          np.where(np.isfinite(left), left + 1.0, np.where(np.isfinite(right), right - 1.0, 0.0)))
    active = (r[None, :] - alpha[None, :] * inside[:, None]) > 0.0  # (pieces, n)
    numerator = c + active @ (alpha * (w1 + w2 * r))
    denominator = a + w2 * (active @ (alpha * alpha))
    candidates = np.clip(numerator / denominator, left, right)
    excess = np.maximum(r[None, :] - alpha[None, :] * candidates[:, None], 0.0)
    values = 0.5 * a * candidates**2 - c * candidates + excess @ np.full(r.size, w1) + 0.5 * w2 * np.sum(excess**2, axis=1)
    return float(candidates[np.argmin(values)])


def _solve_line(problem, stage, v, a, c) -> QpSolution:
    u_ref = problem.reference
    lower, upper = _joint_bounds(problem, stage)
    lo, hi = _interval(v, lower - u_ref, upper - u_ref)
    if stage is Stage.HARD:
        if not lo <= hi:
            return QpSolution(found=False, x=None, status="infeasible", infeasible=True)
        z = min(max(c / a, lo), hi)
        return QpSolution(found=True, x=u_ref + v * z, status="closed_form")
    if not lo <= hi:  # the speed limit alone is infeasible with the task
        return QpSolution(found=False, x=None, status="infeasible", infeasible=True)
    p = problem.parameters
    r = problem.floor - problem.signs * u_ref
    z = _slack_line(v, problem.signs, r, a, c, p.slack_linear_weight, p.slack_quadratic_weight, lo, hi)
    u = u_ref + v * z
    s = np.maximum(problem.floor - problem.signs * u, 0.0)
    return QpSolution(found=True, x=np.concatenate([u, s]), status="closed_form")


def _solve_small_qp(problem, stage, basis, a, c, settings) -> QpSolution:
    """k > 1: the reduced QP in z (hard) or [s; z] (slack) with DAQP."""
    n, k = basis.shape
    u_ref = problem.reference
    lower, upper = _joint_bounds(problem, stage)
    if np.any(lower > upper):
        return QpSolution(found=False, x=None, status="infeasible", infeasible=True)
    clip = lambda values: np.clip(values, -_INFINITY, _INFINITY)  # noqa: E731
    if stage is Stage.HARD:
        hessian, linear = a * np.eye(k), -c
        rows, row_lo, row_hi = basis, clip(lower - u_ref), clip(upper - u_ref)
        bound_lo = bound_hi = np.zeros(0)
    else:
        p = problem.parameters
        hessian = np.diag(np.concatenate([np.full(n, p.slack_quadratic_weight), np.full(k, a)]))
        linear = np.concatenate([np.full(n, p.slack_linear_weight), -c])
        floors = np.hstack([np.eye(n), problem.signs[:, None] * basis])
        box = np.hstack([np.zeros((n, n)), basis])
        rows = np.vstack([floors, box])
        row_lo = clip(np.concatenate([problem.floor - problem.signs * u_ref, lower - u_ref]))
        row_hi = clip(np.concatenate([np.full(n, np.inf), upper - u_ref]))
        bound_lo, bound_hi = np.zeros(n), np.full(n, _INFINITY)
    x, _, exitflag, info = daqp.solve(
        hessian, linear, rows, np.concatenate([bound_hi, row_hi]), np.concatenate([bound_lo, row_lo]),
        np.zeros(bound_lo.size + rows.shape[0], dtype=np.intc), primal_tol=settings.tolerance,
        time_limit=settings.time_limit_s or 0.0,
    )
    iterations = int(info["iterations"])
    if exitflag != 1 or not np.all(np.isfinite(x)):
        return QpSolution(found=False, x=None, status=f"daqp exitflag {int(exitflag)}", iterations=iterations,
                          infeasible=exitflag == -1)
    if stage is Stage.HARD:
        return QpSolution(found=True, x=u_ref + basis @ x, status="reduced_daqp", iterations=iterations)
    u = u_ref + basis @ x[n:]
    return QpSolution(found=True, x=np.concatenate([u, np.maximum(x[:n], 0.0)]), status="reduced_daqp",
                      iterations=iterations)


def solve_nullspace(problem: SlackQp, stage: Stage, settings: SolverSettings) -> QpSolution:
    task = problem.task
    if stage is Stage.RELAXED:
        return QpSolution(found=False, x=None, status="unsupported: the relaxed equality is not reducible")
    if task.pinv.damped:
        return QpSolution(found=False, x=None, status="unsupported: J is near-singular (damped pseudo-inverse)")
    basis = task.pinv.null_basis
    weight = problem.parameters.continuity_weight
    a = 1.0 + weight
    c = weight * (basis.T @ (problem.current - problem.reference))
    k = basis.shape[1]
    if k == 1:
        return _solve_line(problem, stage, basis[:, 0], a, float(c[0]))
    if k == 0:  # square J: u_ref is the only solution
        return _solve_line(problem, stage, np.zeros(problem.n), a, 0.0)
    return _solve_small_qp(problem, stage, basis, a, c, settings)


def first_feasible_stage(problem: SlackQp) -> Stage | None:
    """Exactly the first stage (hard, slack, relaxed) that has a solution; None if undecided.

    The resolver's stage decision for the generic backends (their own infeasibility detection is
    not trusted with it). Relaxed when J is damped (near-singular): the equality is not enforced.
    """
    if problem.task.pinv.damped:
        return Stage.RELAXED
    for stage in (Stage.HARD, Stage.SLACK):
        solution = solve_nullspace(problem, stage, SolverSettings())
        if solution.found:
            return stage
        if not solution.infeasible:
            return None
    return Stage.RELAXED
