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

import math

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


def _line_hard(v, u_ref, sigma, floor: float, bound: float, a: float, c: float) -> float | None:
    """Hard stage, k = 1: z minimising 1/2 a z^2 - c z over the intersection of the joint
    intervals lower_i <= u_ref,i + v_i z <= upper_i; None when the intersection is empty.

    Plain Python floats: for seven joints this is several times faster than numpy calls.
    """
    lo, hi = -math.inf, math.inf
    for vi, ui, si in zip(v, u_ref, sigma):
        lower, upper = (max(floor, -bound), bound) if si > 0 else (-bound, min(-floor, bound))
        if lower > upper:
            return None
        lower -= ui
        upper -= ui
        if abs(vi) <= STILL_JOINT:
            if lower > 0.0 or upper < 0.0:
                return None
            continue
        z_lo, z_hi = (lower / vi, upper / vi) if vi > 0 else (upper / vi, lower / vi)
        lo = max(lo, z_lo)
        hi = min(hi, z_hi)
    if not lo <= hi:
        return None
    return min(max(c / a, lo), hi)


def _line_box(v, u_ref, bound: float) -> tuple[float, float] | None:
    """The z interval allowed by the speed limit alone (None when empty)."""
    lo, hi = -math.inf, math.inf
    if bound == math.inf:
        return lo, hi
    for vi, ui in zip(v, u_ref):
        lower, upper = -bound - ui, bound - ui
        if abs(vi) <= STILL_JOINT:
            if lower > 0.0 or upper < 0.0:
                return None
            continue
        z_lo, z_hi = (lower / vi, upper / vi) if vi > 0 else (upper / vi, lower / vi)
        lo, hi = max(lo, z_lo), min(hi, z_hi)
    return (lo, hi) if lo <= hi else None


def _line_slack(v, u_ref, sigma, floor, a, c, w1, w2, lo, hi) -> float:
    """Slack stage, k = 1: argmin over [lo, hi] of

        f(z) = 1/2 a z^2 - c z + sum_i w1 e_i+ + 1/2 w2 e_i+^2,   e_i = r_i - alpha_i z,

    alpha_i = sigma_i v_i, r_i = floor - sigma_i u_ref,i. f is convex and piecewise quadratic;
    slack i is active for z < r_i / alpha_i when alpha_i > 0 and for z > r_i / alpha_i when
    alpha_i < 0. Sweep the breakpoints from the left: on each piece with active set S,
    f'(z) = (a + w2 sum_S alpha^2) z - (c + sum_S alpha (w1 + w2 r)); the first piece whose
    stationary point is not right of it holds the minimum (at that point, or at its left end, a
    kink). Clip to [lo, hi] (convex in one variable).
    """
    curvature, offset = 0.0, 0.0
    events = []
    for vi, ui, si in zip(v, u_ref, sigma):
        alpha = si * vi
        if abs(alpha) <= STILL_JOINT:  # constant slack max(0, r_i): no effect on z
            continue
        r = floor - si * ui
        square, linear = alpha * alpha, alpha * (w1 + w2 * r)
        if alpha > 0.0:  # active from -inf, leaves at r / alpha
            curvature += square
            offset += linear
            events.append((r / alpha, -square, -linear))
        else:  # enters at r / alpha
            events.append((r / alpha, square, linear))
    events.sort()
    left = -math.inf
    for breakpoint, d_square, d_linear in events:
        z = (c + offset) / (a + w2 * curvature)
        if z <= breakpoint:
            break
        curvature += d_square
        offset += d_linear
        left = breakpoint
    else:
        z = (c + offset) / (a + w2 * curvature)
    return min(max(z, left, lo), hi)


def _solve_line(problem, stage, v, a, c) -> QpSolution:
    data = problem.cache.get("nullspace-line")
    if data is None:  # shared by the hard and slack stages of one resolve
        data = problem.cache["nullspace-line"] = (v.tolist(), problem.reference.tolist(), problem.signs.tolist())
    v_list, u_list, s_list = data
    u_ref = problem.reference
    bound = math.inf if problem.bound is None else problem.bound
    if stage is Stage.HARD:
        z = _line_hard(v_list, u_list, s_list, problem.floor, bound, a, c)
        if z is None:
            return QpSolution(found=False, x=None, status="infeasible", infeasible=True)
        return QpSolution(found=True, x=u_ref + v * z, status="closed_form")
    box = _line_box(v_list, u_list, bound)
    if box is None:  # the speed limit alone is infeasible with the task
        return QpSolution(found=False, x=None, status="infeasible", infeasible=True)
    p = problem.parameters
    z = _line_slack(v_list, u_list, s_list, problem.floor, a, c, p.slack_linear_weight, p.slack_quadratic_weight, *box)
    u = [ui + vi * z for vi, ui in zip(v_list, u_list)]
    floor = problem.floor
    s = [max(floor - si * ui, 0.0) for si, ui in zip(s_list, u)]
    return QpSolution(found=True, x=np.array(u + s), status="closed_form")


def _solve_small_qp(problem, stage, basis, a, c, settings) -> QpSolution:
    """k > 1: the reduced QP in z (hard) or [s; z] (slack) with DAQP."""
    n, k = basis.shape
    u_ref = problem.reference
    lower, upper = _joint_bounds(problem, stage)
    if np.any(lower > upper):
        return QpSolution(found=False, x=None, status="infeasible", infeasible=True)
    clip = lambda values: np.clip(values, -_INFINITY, _INFINITY)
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


def solve_line_staged(problem: SlackQp) -> tuple[Stage, np.ndarray, np.ndarray | None] | None:
    """The hard and slack stages for a 1-D kernel in one call: (stage, u, s or None).

    The resolver's fast lane (same closed forms as :func:`solve_nullspace`, without the per-stage
    QpSolution round trips); None when it does not apply (damped J, kernel not 1-D) or when both
    stages are infeasible (the relaxed stage is then needed).
    """
    task = problem.task
    vector = task.pinv.null_vector
    if vector is None or task.pinv.damped:
        return None
    weight = problem.parameters.continuity_weight
    a = 1.0 + weight
    c = weight * float(vector @ (problem.current - problem.reference))
    v_list, u_list, s_list = vector.tolist(), problem.reference.tolist(), problem.signs.tolist()
    bound = math.inf if problem.bound is None else problem.bound
    floor = problem.floor
    z = _line_hard(v_list, u_list, s_list, floor, bound, a, c)
    if z is not None:
        return Stage.HARD, problem.reference + vector * z, None
    box = _line_box(v_list, u_list, bound)
    if box is None:
        return None
    p = problem.parameters
    z = _line_slack(v_list, u_list, s_list, floor, a, c, p.slack_linear_weight, p.slack_quadratic_weight, *box)
    u = [ui + vi * z for vi, ui in zip(v_list, u_list)]
    slack = [max(floor - si * ui, 0.0) for si, ui in zip(s_list, u)]
    return Stage.SLACK, np.array(u), np.array(slack)


def solve_nullspace(problem: SlackQp, stage: Stage, settings: SolverSettings) -> QpSolution:
    task = problem.task
    if stage is Stage.RELAXED:
        return QpSolution(found=False, x=None, status="unsupported: the relaxed equality is not reducible")
    if task.pinv.damped:
        return QpSolution(found=False, x=None, status="unsupported: J is near-singular (damped pseudo-inverse)")
    weight = problem.parameters.continuity_weight
    a = 1.0 + weight
    vector = task.pinv.null_vector
    if vector is not None:  # k = 1, the paper's 6-D task
        c = weight * float(vector @ (problem.current - problem.reference))
        return _solve_line(problem, stage, vector, a, c)
    basis = task.pinv.null_basis
    if basis.shape[1] == 0:  # square J: u_ref is the only solution
        return _solve_line(problem, stage, np.zeros(problem.n), a, 0.0)
    c = weight * (basis.T @ (problem.current - problem.reference))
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
