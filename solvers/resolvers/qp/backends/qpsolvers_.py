"""Any QP solver qpsolvers has installed, through its one ``solve_problem`` function.

The other backends call their solvers' own APIs (persistent objects, tuned settings: docs/qp.md);
this one trades that for reach: ``QpParameters.solver`` names any entry of
``qpsolvers.available_solvers`` (daqp, osqp, proxqp, and whatever else is installed), so a user can
try a solver the project does not wrap. qpsolvers' form is one-sided,

    minimise 1/2 x^T P x + q^T x  s.t.  G x <= h,  A x = b,  lb <= x <= ub,

so each two-sided row g_lo <= G_i x <= g_hi becomes up to two one-sided rows (an infinite side is
dropped). The accuracy is passed under the solver's own option names where they are known
(:data:`TOLERANCE_OPTIONS`); any other solver runs at its defaults, and the resolver's verification
(:mod:`..verify`) still rejects an answer that misses the constraints.
"""

from __future__ import annotations

import numpy as np
import qpsolvers
import scipy.sparse as sp

from ..problem import SlackQp, Stage
from . import QpSolution, SolverSettings, trivially_infeasible

#: Accuracy options by solver: names of the keyword arguments that take ``settings.tolerance``.
TOLERANCE_OPTIONS = {
    "daqp": ("primal_tol",),
    "osqp": ("eps_abs", "eps_rel"),
    "proxqp": ("eps_abs",),
}
#: Other options by solver. OSQP's ADMM alone reaches 1e-9 only slowly; polishing solves the
#: active set's KKT system exactly (as the ``osqp`` backend does). ProxQP's functional API has no
#: ``eps_primal_inf``, and at its default it falsely certified 5 of the paper manoeuvre's 341
#: feasible stages infeasible (measured, tests/solvers/resolvers/qp/backends/test_qpsolvers.py):
#: solving for the closest feasible problem instead answers them (the problem is feasible, so
#: that is the problem itself); see :data:`ALSO_SOLVED`.
EXTRA_OPTIONS = {"osqp": {"polishing": True, "max_iter": 20000}, "proxqp": {"primal_infeasibility_solving": True}}
#: Preferred solvers when ``QpParameters.solver`` is None, the first installed one is used.
PREFERENCE = ("daqp", "proxqp", "osqp")


#: Solver statuses qpsolvers does not count as found whose x is still an answer to check
#: (the resolver verifies every answer against the constraints before it is used).
ALSO_SOLVED = {"proxqp": "PROXQP_SOLVED_CLOSEST_PRIMAL_FEASIBLE"}


def _status_name(solution) -> str:
    info = solution.extras.get("info") if isinstance(solution.extras, dict) else None
    status = getattr(info, "status", None)
    return getattr(status, "name", "") if status is not None else ""


def available_solvers() -> tuple[str, ...]:
    """Solvers qpsolvers can call on this machine."""
    return tuple(qpsolvers.available_solvers)


def default_solver() -> str | None:
    installed = available_solvers()
    return next((name for name in PREFERENCE if name in installed), installed[0] if installed else None)


def _one_sided(G: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> tuple[np.ndarray | None, np.ndarray | None]:
    upper_rows, lower_rows = np.isfinite(upper), np.isfinite(lower)
    rows = np.vstack([G[upper_rows], -G[lower_rows]])
    if rows.shape[0] == 0:
        return None, None
    return rows, np.concatenate([upper[upper_rows], -lower[lower_rows]])


def solve_qpsolvers(problem: SlackQp, stage: Stage, settings: SolverSettings) -> QpSolution:
    qp = problem.standard_form(stage)
    if trivially_infeasible(qp):
        return QpSolution(found=False, x=None, status="infeasible bounds", infeasible=True)
    solver = settings.solver or default_solver()
    if solver is None:
        return QpSolution(found=False, x=None, status="qpsolvers has no solver installed")
    G, h = _one_sided(qp.G, qp.g_lo, qp.g_hi)
    equalities = qp.A.shape[0] > 0
    options = {name: settings.tolerance for name in TOLERANCE_OPTIONS.get(solver, ())}
    options.update(EXTRA_OPTIONS.get(solver, {}))
    if settings.time_limit_s is not None and solver == "osqp":
        options["time_limit"] = settings.time_limit_s
    P, A = qp.P, qp.A if equalities else None
    if solver not in qpsolvers.dense_solvers:  # a sparse-only solver (OSQP): hand it CSC matrices
        P, G, A = (None if m is None else sp.csc_matrix(m) for m in (P, G, A))
    standard = qpsolvers.Problem(P, qp.q, G, h, A, qp.b if equalities else None, qp.lb, qp.ub)
    solution = qpsolvers.solve_problem(standard, solver=solver, **options)
    x = solution.x
    answered = bool(solution.found) or (solver in ALSO_SOLVED and _status_name(solution) == ALSO_SOLVED[solver])
    found = answered and x is not None and bool(np.all(np.isfinite(x)))
    return QpSolution(
        found=found,
        x=np.array(x) if found else None,
        status=f"{solver}: {_status_name(solution) or ('found' if found else 'not found')}",
        y=solution.y if found else None,
        z=solution.z if found else None,
        z_box=solution.z_box if found else None,
    )
