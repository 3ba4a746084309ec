"""QP backends behind one function signature and one result type (qpsolvers-style).

:data:`BACKEND_MODULES` is the one list of backends: name -> module of this package that defines
``solve_<name>``. Imports are optional, as in qpsolvers: a backend whose solver package is missing
is left out of :data:`BACKENDS` (why is kept in :data:`UNAVAILABLE`) and the others still work.
Every entry of :data:`BACKENDS` is a callable

    backend(problem: SlackQp, stage: Stage, settings: SolverSettings) -> QpSolution

that solves one stage of the slack QP and returns x in that stage's layout ([u; s; t], scaled).
The generic backends (``osqp``, ``proxsuite``, ``daqp``, and ``qpsolvers`` with any solver that
package has installed) solve ``problem.standard_form(stage)``; ``nullspace`` eliminates the
equality through ker J first.

The registry is a plain module-level dict on purpose: fault-injection tests replace an entry
(``monkeypatch.setitem(BACKENDS, "osqp", broken)``) to make a backend raise, not converge,
report a wrong status or take too long, and the resolver must fall back.
"""

from __future__ import annotations

import importlib
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ....parameters.fields import ParameterError
from ....parameters.qp import QP_BACKENDS
from ..problem import SlackQp, Stage, StandardQp


#: DAQP's "no bound": it takes no inf and reads a bound of this magnitude as absent (the daqp and
#: nullspace backends clip their bounds to it).
DAQP_INFINITY = 1e30


@dataclass(frozen=True)
class SolverSettings:
    """Accuracy and time budget passed to every backend.

    Attributes:
        tolerance: absolute and relative accuracy, scaled units (units of v_s).
        time_limit_s: wall-time limit a backend may enforce itself (OSQP does), or None.
        solver: the solver the ``qpsolvers`` backend calls (None: its default); others ignore it.
    """

    tolerance: float = 1e-9
    time_limit_s: float | None = None
    solver: str | None = None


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


Backend = Callable[["SlackQp", "Stage", SolverSettings], QpSolution]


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


#: Every backend, in the default fallback order (fastest reliable first; docs/qp.md has the
#: numbers): name -> module of this package. The modules of solver packages end in ``_`` so that
#: they do not shadow the package they wrap.
BACKEND_MODULES = {
    "nullspace": "nullspace",
    "daqp": "daqp_",
    "proxsuite": "proxsuite_",
    "osqp": "osqp_",
    "qpsolvers": "qpsolvers_",
}
BACKEND_NAMES = QP_BACKENDS  # the parameters' list: BACKEND_MODULES has one module for each
#: Backends tried when ``QpParameters.fallbacks`` is None: every installed one but ``qpsolvers``,
#: which calls the same solvers again through a generic interface (it is there to be chosen).
EXCLUDED_FROM_DEFAULT_CHAIN = ("qpsolvers",)


def _load() -> tuple[dict[str, Backend], dict[str, str]]:
    """Import every backend; one whose solver package is missing is reported, not fatal."""
    loaded, unavailable = {}, {}
    for name, module_name in BACKEND_MODULES.items():
        try:
            module = importlib.import_module(f"{__name__}.{module_name}")
        except ImportError as exc:
            unavailable[name] = f"not installed ({exc})"
            continue
        loaded[name] = getattr(module, f"solve_{name}")
    return loaded, unavailable


#: name -> backend, for the installed backends; monkeypatch entries to inject faults.
BACKENDS: dict[str, Backend]
#: name -> why it is not installed, for the others.
UNAVAILABLE: dict[str, str]
BACKENDS, UNAVAILABLE = _load()
#: The chain when ``QpParameters.fallbacks`` is None, in order.
DEFAULT_CHAIN = tuple(name for name in BACKEND_NAMES if name in BACKENDS and name not in EXCLUDED_FROM_DEFAULT_CHAIN)


class UnknownBackendError(ParameterError):
    """A backend (or the qpsolvers ``solver``) the parameters name is not installed here."""


def chain_of(parameters) -> tuple[str, ...]:
    """The backends a :class:`~solvers.parameters.QpParameters` tries, in order: ``backend``, then
    ``fallbacks`` (None: :data:`DEFAULT_CHAIN`). Raises :class:`UnknownBackendError` naming the field
    when one of them, or the qpsolvers ``solver``, is not installed."""
    for field, names in (("backend", (parameters.backend,)), ("fallbacks", parameters.fallbacks or ())):
        for name in names:
            if name in UNAVAILABLE:
                raise UnknownBackendError(field, f"backend {name!r} is {UNAVAILABLE[name]}; installed: "
                                          f"{', '.join(BACKENDS)}", "QpParameters")
    if parameters.solver is not None:
        # imported here, as _load imports every backend: the module needs qpsolvers, an optional
        # package (absent: the backend is in UNAVAILABLE), and it imports this package's types
        from .qpsolvers_ import available_solvers

        installed = available_solvers()
        if parameters.solver not in installed:
            raise UnknownBackendError("solver", f"qpsolvers has no solver {parameters.solver!r} installed; "
                                      f"installed: {', '.join(installed) or 'none'}", "QpParameters")
    rest = parameters.fallbacks if parameters.fallbacks is not None else DEFAULT_CHAIN
    return (parameters.backend,) + tuple(name for name in rest if name != parameters.backend)

__all__ = [
    "BACKENDS", "BACKEND_MODULES", "BACKEND_NAMES", "DAQP_INFINITY", "DEFAULT_CHAIN", "Backend", "PerThreadSolvers", "QpSolution", "SolverSettings",
    "UNAVAILABLE", "UnknownBackendError", "chain_of", "trivially_infeasible",
]
