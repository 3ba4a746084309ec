"""The specialised path: eliminate the task equality through the null space of J.

With J full row rank (not damped), every solution of J u = x_dot / v_s is

    u = u_ref + N z,      u_ref = J^+ x_dot / v_s,   N (n, k) an orthonormal basis of ker J,

and since u_ref is orthogonal to ker J the objective becomes, up to a constant,

    1/2 a |z|^2 - c^T z  (+ w_1 sum(s) + 1/2 w_2 |s|^2),   a = 1 + w_c,   c = w_c N^T (u_now - u_ref),

subject to, per joint i, the floor sigma_i (u_ref,i + N_i z) + s_i >= 1 + margin and the box
lb_i <= u_ref,i + N_i z <= ub_i of the call's :class:`..constraints.QpConstraints`. For the paper's
7-joint arm and a 6-D twist k = 1: the box and the slew bound are one interval of z
(:meth:`..constraints.QpConstraints.window`) and both stages have closed forms (:mod:`..line`:
intervals for the hard stage, a breakpoint sweep of a convex piecewise quadratic for the slack
stage).

For k > 1 (e.g. a 3-D position task: k = 4) the reduced QP (k, or k + n with slack, variables)
goes to DAQP, with the box and without a slew bound (the slew is defined on a 1-D kernel). The
relaxed stage keeps the equality out, so it is not reducible: this backend reports it unsupported
and the resolver hands it to the next backend.

Tested against the generic QP (tests/solvers/resolvers/qp/backends/test_nullspace.py).
"""

from __future__ import annotations

import numpy as np

try:
    import daqp
except ImportError:  # the paper's 1-D kernel needs no solver; larger kernels then go to the next backend
    daqp = None

from ..line import solve_line
from ..problem import SlackQp, Stage
from . import DAQP_INFINITY as _INFINITY
from . import QpSolution, SolverSettings


def _joint_bounds(problem: SlackQp, stage: Stage) -> tuple[np.ndarray, np.ndarray]:
    """Bounds lb <= u <= ub per joint: speed and joint limits, plus the floor in the hard stage."""
    lower, upper = problem.velocity_box()
    if stage is Stage.HARD:
        positive = problem.signs > 0
        lower = np.where(positive, np.maximum(lower, problem.floor), lower)
        upper = np.where(positive, upper, np.minimum(upper, -problem.floor))
    return lower, upper


def _solve_line(problem: SlackQp, stage: Stage, normal: list) -> QpSolution:
    """k <= 1: the closed form of :func:`..line.solve_line`, as the scaled stage layout [u; s]."""
    task = problem.task
    particular = task.particular.tolist()
    stage, z, signs = solve_line(normal, particular, task.dq_now.tolist(), problem.signs.tolist(),
                                 problem.scale, problem.constraints, problem.parameters, stage)
    if z is None:
        return QpSolution(found=False, x=None, status="infeasible", infeasible=True)
    scale = problem.scale
    floor = problem.floor
    u = [(p_i + n_i * z) / scale for n_i, p_i in zip(normal, particular)]
    if stage is Stage.HARD:
        return QpSolution(found=True, x=np.array(u), status="closed_form")
    slack = [max(floor - sign * u_i, 0.0) for sign, u_i in zip(signs, u)]
    return QpSolution(found=True, x=np.array(u + slack), status="closed_form")


def _solve_small_qp(problem, stage, basis, a, c, settings) -> QpSolution:
    """k > 1: the reduced QP in z (hard) or [s; z] (slack) with DAQP."""
    if daqp is None:
        return QpSolution(found=False, x=None, status="unsupported: a kernel of dimension > 1 needs daqp (not installed)")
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
        hessian = np.diag(np.concatenate([np.full(n, p.advanced.slack_quadratic_weight), np.full(k, a)]))
        linear = np.concatenate([np.full(n, p.advanced.slack_linear_weight), -c])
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
    vector = task.pinv.null_vector
    if vector is not None:  # k = 1, the paper's 6-D task
        return _solve_line(problem, stage, vector.tolist())
    basis = task.pinv.null_basis
    if basis.shape[1] == 0:  # square J: u_ref is the only solution (a line that does not move)
        return _solve_line(problem, stage, [0.0] * problem.n)
    # k > 1: the reduced QP in z
    weight = problem.parameters.continuity_weight
    a = 1.0 + weight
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
