"""Readiness: every registered resolver's variants (for the QP, each installed backend on its own)
answer a tiny well-posed problem.

Run once at start-up as a warm-up (the first solve of some backends pays for their set-up, e.g.
~0.2 s for ProxSuite here, which must not land on a client's request) and on every ``/readyz``.
The variants come from the registry (:meth:`solvers.resolvers.ResolverSpec.readiness_variants`).
"""

from __future__ import annotations

import numpy as np

from solvers.model import FreeFloatingModel
from solvers.resolvers import Status, resolve, resolver_names, resolver_spec

from .resolvers import fallback_count


def _candidates() -> dict[str, object]:
    resolvers = {}
    for name in resolver_names():
        spec = resolver_spec(name)
        for label, parameters in spec.readiness_variants().items():
            resolvers[label] = spec.build(parameters)
    return resolvers


_RESOLVERS = _candidates()


def _status(model: FreeFloatingModel, resolver) -> str:
    try:
        q = np.full(model.dof, 0.3)
        jacobian = model.generalized_jacobian(model.configuration(q))
        # Fast enough that the particular solution clears most floors: feasible for every stage.
        twist = np.array([0.1, 0.05, 0.02, 0.01, 0.01, 0.01])
        result = resolve(resolver, jacobian, twist, np.full(model.dof, 0.01), model.robot.stribeck_velocity)
    except Exception as exc:  # readiness reports any failure, it never raises
        return f"error: {type(exc).__name__}"
    if result.status is Status.FAILED:
        return "failed: " + "; ".join(note.message for note in result.diagnostics.notes)
    if fallback_count(result.details):  # the variant itself did not answer
        return "fell back: " + "; ".join(note.message for note in result.diagnostics.notes)
    return "ok"


def check_resolvers(model: FreeFloatingModel) -> dict[str, str]:
    """'ok' or what went wrong, per resolver variant (``qp/<backend>`` for each QP backend)."""
    return {name: _status(model, resolver) for name, resolver in _RESOLVERS.items()}
