"""Readiness: every registered resolver's variants (for the QP, each installed backend on its own)
answer a tiny well-posed problem.

Run once at start-up as a warm-up (the first solve of some backends pays for their set-up, e.g.
~0.2 s for ProxSuite here, which must not land on a client's request) and for ``/readyz`` at most
once per :data:`READINESS_TTL_SECONDS` (:class:`CachedReadiness`): the probe is open and runs on
the event loop, and each check costs about three resolves, so however often it is called its cost
stays bounded. The variants come from the registry
(:meth:`solvers.resolvers.ResolverSpec.readiness_variants`).
"""

from __future__ import annotations

import time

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


#: How long a ``/readyz`` answer is reused, s.
READINESS_TTL_SECONDS = 2.0


class CachedReadiness:
    """:func:`check_resolvers` of one model, run again only once its last result is ``ttl`` old.
    Used from the event loop only (one caller at a time)."""

    def __init__(self, ttl: float = READINESS_TTL_SECONDS) -> None:
        self.ttl = ttl
        self._model: FreeFloatingModel | None = None
        self._checked = float("-inf")
        self._result: dict[str, str] = {}

    def check(self, model: FreeFloatingModel) -> dict[str, str]:
        now = time.monotonic()
        if model is not self._model or now - self._checked >= self.ttl:
            self._result = check_resolvers(model)
            self._model, self._checked = model, now
        return self._result
