"""QP backends behind one function signature and one result type (qpsolvers-style).

Every entry of :data:`BACKENDS` is a callable

    backend(problem: SlackQp, stage: Stage, settings: SolverSettings) -> QpSolution

that solves one stage of the slack QP and returns x in that stage's layout ([u; s; t], scaled).
The generic backends (``osqp``, ``proxsuite``, ``daqp``) solve ``problem.standard_form(stage)``;
``nullspace`` eliminates the equality through ker J first.

The registry is a plain module-level dict on purpose: fault-injection tests replace an entry
(``monkeypatch.setitem(BACKENDS, "osqp", broken)``) to make a backend raise, not converge,
report a wrong status or take too long, and the resolver must fall back.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..problem import SlackQp, Stage, StandardQp


@dataclass(frozen=True)
class SolverSettings:
    """Accuracy and time budget passed to every backend.

    Attributes:
        tolerance: absolute and relative accuracy, scaled units (units of v_s).
        time_limit_s: wall-time limit a backend may enforce itself (OSQP does), or None.
    """

    tolerance: float = 1e-9
    time_limit_s: float | None = None


@dataclass(slots=True)
class QpSolution:
    """What a backend returns.

    Attributes:
        found: a solution was found (solver status "solved"); x is then set.
        x: primal solution in the stage layout (scaled), or None.
        status: the solver's own status, as a string.
        iterations: solver iterations (0 for closed forms).
        infeasible: the solver *certified* the stage infeasible (the next stage is then tried).
        y: equality multipliers (A x = b), if the backend gives them.
        z: inequality multipliers (G x), if given.
        z_box: bound multipliers (x), if given.
        extras: anything else worth keeping (raw info objects are not JSON, keep them out).
    """

    found: bool
    x: np.ndarray | None
    status: str
    iterations: int = 0
    infeasible: bool = False
    y: np.ndarray | None = None
    z: np.ndarray | None = None
    z_box: np.ndarray | None = None
    extras: dict[str, Any] = field(default_factory=dict)


Backend = Callable[[SlackQp, Stage, SolverSettings], QpSolution]


def trivially_infeasible(qp: StandardQp) -> bool:
    """A bound or row whose lower end exceeds its upper end (e.g. dq_max below the floor).

    Checked before calling a solver, since some (OSQP) refuse such data with an exception.
    """
    return bool(np.any(qp.lb > qp.ub) or np.any(qp.g_lo > qp.g_hi))


class PerThreadSolvers:
    """Persistent solver objects, one per thread and per problem shape key.

    The HTTP service resolves in a thread pool: a solver object (its factorisation and warm
    start) must never be shared between threads; within a thread it is reused across calls.
    """

    def __init__(self):
        self._local = threading.local()

    def get(self, key) -> Any | None:
        return getattr(self._local, "solvers", {}).get(key)

    def put(self, key, solver) -> None:
        if not hasattr(self._local, "solvers"):
            self._local.solvers = {}
        self._local.solvers[key] = solver

    def drop(self, key) -> None:
        """Forget a solver after a failed solve: its warm start (and, after bad data, its
        internal state) must not poison the next call."""
        getattr(self._local, "solvers", {}).pop(key, None)


def _load() -> dict[str, Backend]:
    from .daqp_ import solve_daqp
    from .nullspace import solve_nullspace
    from .osqp_ import solve_osqp
    from .proxsuite_ import solve_proxsuite

    return {"nullspace": solve_nullspace, "daqp": solve_daqp, "proxsuite": solve_proxsuite, "osqp": solve_osqp}


#: name -> backend; monkeypatch entries to inject faults.
BACKENDS: dict[str, Backend] = _load()

__all__ = ["BACKENDS", "Backend", "PerThreadSolvers", "QpSolution", "SolverSettings", "trivially_infeasible"]
