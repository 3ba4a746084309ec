"""OSQP through its own API, with a persistent solver object per thread and problem shape.

qpsolvers' OSQP wrapper sets the solver up on every call (measured: 860 us against
108 us for a reused object), so the solver is set up once per (thread, stage, shape) and later
calls only ``update`` the vectors and matrix values. Matrices are given a *dense* sparsity
pattern (explicit zeros included) so that a zero entry of J* in one state and not in the next
never changes the pattern. Polishing is on: OSQP's ADMM alone would need many iterations to
reach 1e-9; the polish step solves the KKT system of the detected active set exactly. A fixed
rho-adaptation interval (25) avoided the iteration-limit runs seen with the default on thin
feasible sets; OSQP still reports "primal infeasible inaccurate" on a few of those (2 of 50 tasks
with a known zero-slack solution, docs/qp.md), which the resolver rejects and falls back from.

OSQP form: minimise 1/2 x^T P x + q^T x subject to l <= [A; G; I] x <= u.
"""

from __future__ import annotations

import numpy as np
import osqp
import scipy.sparse as sp

from ..problem import SlackQp, Stage, StandardQp
from . import PerThreadSolvers, QpSolution, SolverSettings, trivially_infeasible

_SOLVERS = PerThreadSolvers()
_SOLVED = osqp.SolverStatus.OSQP_SOLVED
_PRIMAL_INFEASIBLE = osqp.SolverStatus.OSQP_PRIMAL_INFEASIBLE


class _Persistent:
    """An OSQP object and the index maps from dense matrices to its CSC value arrays."""

    def __init__(self, qp: StandardQp, settings: SolverSettings):
        size = qp.layout.size
        stacked = _stacked(qp)
        a_pattern = sp.csc_matrix(np.ones(stacked.shape))
        p_pattern = sp.csc_matrix(np.triu(np.ones((size, size))))
        self.a_index = (a_pattern.indices, np.repeat(np.arange(size), np.diff(a_pattern.indptr)))
        self.p_index = (p_pattern.indices, np.repeat(np.arange(size), np.diff(p_pattern.indptr)))
        a_pattern.data = stacked[self.a_index]
        p_pattern.data = qp.P[self.p_index]
        lower, upper = _bounds(qp)
        self.solver = osqp.OSQP()
        self.solver.setup(
            p_pattern, qp.q, a_pattern, lower, upper,
            verbose=False, eps_abs=settings.tolerance, eps_rel=settings.tolerance,
            eps_prim_inf=1e-10, eps_dual_inf=1e-10, polishing=True, polish_refine_iter=5,
            max_iter=20000, warm_starting=True, adaptive_rho_interval=25,
            **({"time_limit": settings.time_limit_s} if settings.time_limit_s else {}),
        )
        self.settings = settings

    def solve(self, qp: StandardQp):
        self.solver.update(
            q=qp.q, l=_bounds(qp)[0], u=_bounds(qp)[1], Px=qp.P[self.p_index], Ax=_stacked(qp)[self.a_index]
        )
        return self.solver.solve(raise_error=False)


def _stacked(qp: StandardQp) -> np.ndarray:
    return np.vstack([qp.A, qp.G, np.eye(qp.layout.size)])


def _bounds(qp: StandardQp) -> tuple[np.ndarray, np.ndarray]:
    return np.concatenate([qp.b, qp.g_lo, qp.lb]), np.concatenate([qp.b, qp.g_hi, qp.ub])


def solve_osqp(problem: SlackQp, stage: Stage, settings: SolverSettings) -> QpSolution:
    qp = problem.standard_form(stage)
    if trivially_infeasible(qp):
        return QpSolution(found=False, x=None, status="infeasible bounds", infeasible=True)
    key = (stage, qp.layout.size, qp.A.shape[0], qp.G.shape[0], settings)
    persistent = _SOLVERS.get(key)
    if persistent is None:
        persistent = _Persistent(qp, settings)
        _SOLVERS.put(key, persistent)
    result = persistent.solve(qp)
    info = result.info
    found = info.status_val == _SOLVED and result.x is not None and np.all(np.isfinite(result.x))
    if not found:
        _SOLVERS.drop(key)
    n_eq, n_in = qp.A.shape[0], qp.G.shape[0]
    y = result.y if found else None
    return QpSolution(
        found=bool(found),
        x=np.array(result.x) if found else None,
        status=str(info.status),
        iterations=int(info.iter),
        infeasible=info.status_val == _PRIMAL_INFEASIBLE,
        # OSQP's multipliers are for l <= Ax <= u with the sign convention P x + q + A^T y = 0.
        y=None if y is None else y[:n_eq],
        z=None if y is None else y[n_eq:n_eq + n_in],
        z_box=None if y is None else y[n_eq + n_in:],
        extras={"polish": int(getattr(info, "status_polish", 0))},
    )
