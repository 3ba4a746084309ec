"""Readiness: every resolver, and every QP backend on its own, answers a tiny well-posed problem.

Run once at start-up as a warm-up (the first solve of some backends pays for their set-up, e.g.
~0.2 s for ProxSuite here, which must not land on a client's request) and on every ``/readyz``.
"""

from __future__ import annotations

import numpy as np

from solvers.model import FreeFloatingModel
from solvers.resolvers import Status, make_resolver, resolve
from solvers.resolvers.qp.parameters import BACKEND_NAMES, QpParameters


def _candidates() -> dict[str, object]:
    resolvers = {"pinv": make_resolver("pinv"), "gpm": make_resolver("gpm")}
    for backend in BACKEND_NAMES:
        # No fallbacks: the named backend itself must answer.
        resolvers[f"qp/{backend}"] = make_resolver("qp", QpParameters(backend=backend, fallbacks=()))
    return resolvers


_RESOLVERS = _candidates()


def _status(model: FreeFloatingModel, name: str, resolver) -> str:
    try:
        q = np.full(model.dof, 0.3)
        jacobian = model.generalized_jacobian(model.configuration(q))
        # Fast enough that the particular solution clears most floors: feasible for every stage.
        twist = np.array([0.1, 0.05, 0.02, 0.01, 0.01, 0.01])
        result = resolve(resolver, jacobian, twist, np.full(model.dof, 0.01), model.robot.stribeck_velocity)
    except Exception as exc:  # readiness reports any failure, it never raises
        return f"error: {type(exc).__name__}"
    if result.status is Status.FAILED:
        return "failed: " + "; ".join(result.diagnostics.notes)
    if name.startswith("qp/") and result.details.get("backend") != name[3:]:
        return "fell back: " + "; ".join(result.diagnostics.notes)
    return "ok"


def check_resolvers(model: FreeFloatingModel) -> dict[str, str]:
    """'ok' or what went wrong, per resolver (``qp/<backend>`` for each QP backend)."""
    return {name: _status(model, name, resolver) for name, resolver in _RESOLVERS.items()}
