"""ProxQP (ProxSuite's dense solver) through its own API, persistent per thread and shape.

At its default settings (as qpsolvers calls it) ProxQP reports "primal infeasible" on 18 % of this
arm's steps of a feasible slack QP; it needs ``eps_primal_inf = 1e-12`` and
``check_duality_gap = True``: set here. With 1e-12, on a *genuinely* infeasible hard stage it runs
to its iteration limit (10 000 outer iterations, 47 ms; with the default inner limit, 28 s for one
call), and it certifies some feasible but thin hard stages infeasible (3 of 32 tried); so
the resolver decides stage feasibility exactly itself and hands ProxQP feasible stages only, with
``primal_infeasibility_solving`` on (those 3 then came back "solved closest primal feasible",
within 4e-7 v_s of DAQP; the answer is verified like any other), and the iterations are capped
(200 outer, 50 inner): an inconclusive run is a failure and the resolver falls back. Infinite
bounds are passed as +-1e20 (ProxQP's "no bound").

ProxQP form: minimise 1/2 x^T H x + g^T x s.t. A x = b, l <= C x <= u, l_box <= x <= u_box.
"""

from __future__ import annotations

import numpy as np
from proxsuite import proxqp

from ..problem import SlackQp, Stage
from . import PerThreadSolvers, QpSolution, SolverSettings, trivially_infeasible

_SOLVERS = PerThreadSolvers()
_INFINITY = 1e20
_Output = proxqp.QPSolverOutput


def _finite(values: np.ndarray) -> np.ndarray:
    return np.clip(values, -_INFINITY, _INFINITY)


def solve_proxsuite(problem: SlackQp, stage: Stage, settings: SolverSettings) -> QpSolution:
    qp = problem.standard_form(stage)
    if trivially_infeasible(qp):
        return QpSolution(found=False, x=None, status="infeasible bounds", infeasible=True)
    n, n_eq, n_in = qp.layout.size, qp.A.shape[0], qp.G.shape[0]
    key = (stage, n, n_eq, n_in, settings)
    data = (qp.P, qp.q, qp.A, qp.b, qp.G, _finite(qp.g_lo), _finite(qp.g_hi), _finite(qp.lb), _finite(qp.ub))
    solver = _SOLVERS.get(key)
    if solver is None:
        solver = proxqp.dense.QP(n, n_eq, n_in, True)
        s = solver.settings
        s.eps_abs = settings.tolerance
        s.eps_rel = 0.0
        s.eps_primal_inf = 1e-12
        s.eps_dual_inf = 1e-12
        s.check_duality_gap = True
        s.eps_duality_gap_abs = settings.tolerance
        s.eps_duality_gap_rel = 0.0
        s.max_iter = 200
        s.max_iter_in = 50
        s.primal_infeasibility_solving = True
        s.verbose = False
        s.initial_guess = proxqp.InitialGuess.NO_INITIAL_GUESS
        _SOLVERS.put(key, solver)
    # init, not update: update keeps the previous call's preconditioner and proximal parameters,
    # which makes later solves history-dependent (a miss at 1000 v_s after other tasks); init on
    # the kept object still saves the allocation.
    solver.init(*data)
    solver.solve()
    results = solver.results
    status = results.info.status
    solved = status in (_Output.PROXQP_SOLVED, _Output.PROXQP_SOLVED_CLOSEST_PRIMAL_FEASIBLE)
    found = solved and np.all(np.isfinite(results.x))
    if not found:
        _SOLVERS.drop(key)
    return QpSolution(
        found=bool(found),
        x=np.array(results.x) if found else None,
        status=status.name,
        iterations=int(results.info.iter),
        infeasible=status == _Output.PROXQP_PRIMAL_INFEASIBLE,
        # ProxQP: H x + g + A^T y + C^T z + z_box = 0.
        y=np.array(results.y) if found else None,
        z=np.array(results.z[:n_in]) if found else None,
        z_box=np.array(results.z[n_in:]) if found else None,
    )
