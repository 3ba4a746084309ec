"""DAQP (dual active-set, dense): stateless, exact on the active set it finds.

DAQP form: minimise 1/2 x^T H x + f^T x s.t. blower <= A x <= bupper, where the first entries of
the bound vectors beyond A's rows are simple bounds on x, and ``sense = 5`` marks an equality.
H must be positive definite, which every stage's Hessian is (w_2, w_t > 0).
"""

from __future__ import annotations

import daqp
import numpy as np

from ..problem import SlackQp, Stage
from . import DAQP_INFINITY as _INFINITY
from . import QpSolution, SolverSettings, trivially_infeasible

_EQUALITY = 5
#: DAQP exit flags: 1 optimal, 2 soft optimal, -1 infeasible, -2 cycling, -3 unbounded,
#: -4 iteration limit, -5 non-convex, -6 overdetermined initial active set.
_EXIT = {1: "optimal", 2: "soft_optimal", -1: "infeasible", -2: "cycling", -3: "unbounded",
         -4: "iteration_limit", -5: "nonconvex", -6: "overdetermined_start"}


def solve_daqp(problem: SlackQp, stage: Stage, settings: SolverSettings) -> QpSolution:
    qp = problem.standard_form(stage)
    if trivially_infeasible(qp):
        return QpSolution(found=False, x=None, status="infeasible bounds", infeasible=True)
    n, n_eq, n_in = qp.layout.size, qp.A.shape[0], qp.G.shape[0]
    rows = np.vstack([qp.G, qp.A])
    upper = np.clip(np.concatenate([qp.ub, qp.g_hi, qp.b]), -_INFINITY, _INFINITY)
    lower = np.clip(np.concatenate([qp.lb, qp.g_lo, qp.b]), -_INFINITY, _INFINITY)
    sense = np.zeros(n + n_in + n_eq, dtype=np.intc)
    sense[n + n_in:] = _EQUALITY
    x, _, exitflag, info = daqp.solve(
        qp.P, qp.q, rows, upper, lower, sense,
        primal_tol=settings.tolerance, time_limit=settings.time_limit_s or 0.0,
    )
    found = exitflag == 1 and np.all(np.isfinite(x))
    lam = info["lam"]
    return QpSolution(
        found=bool(found),
        x=np.array(x) if found else None,
        status=_EXIT.get(int(exitflag), f"exitflag {int(exitflag)}"),
        iterations=int(info["iterations"]),
        infeasible=exitflag == -1,
        # DAQP: H x + f + A_all^T lam = 0 (lam > 0 on an active upper bound, < 0 on a lower one).
        z_box=lam[:n].copy() if found else None,
        z=lam[n:n + n_in].copy() if found else None,
        y=lam[n + n_in:].copy() if found else None,
    )
