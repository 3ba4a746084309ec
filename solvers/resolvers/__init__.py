"""Redundancy resolvers behind one interface, selected by name through one registry.

``pinv`` (J^+ x_dot, the baseline), ``gpm`` (the paper, eqs. 8-11) and ``qp`` (slack QP) are
registered here (:mod:`.registry`). Build one with :func:`make_resolver` and run it through
:func:`resolve`, which adds the common diagnostics. A new resolver is one module (parameters,
details, resolver class) and one :func:`register` call; docs/resolvers.md shows one.
"""

from __future__ import annotations

from .base import Diagnostics, Resolution, ResolveResult, Resolver, Status, VelocityTask, resolve
from .gpm import GpmDetails, GpmParameters, GpmResolver
from .pinv import PinvParameters, PinvResolver
from .qp import QpDetails, QpParameters, QpResolver
from .qp.backends import BACKENDS
from .registry import (
    ParameterError,
    ResolverSpec,
    UnknownResolverError,
    make_resolver,
    register,
    resolver_names,
    resolver_spec,
    unregister,
)


def _qp_readiness() -> dict[str, QpParameters]:
    """One variant per installed QP backend, fallbacks disabled: the named backend itself must answer."""
    return {f"qp/{backend}": QpParameters(backend=backend, fallbacks=()) for backend in BACKENDS}


register(ResolverSpec("pinv", PinvParameters, PinvResolver))
register(ResolverSpec("gpm", GpmParameters, GpmResolver, GpmDetails))
register(ResolverSpec("qp", QpParameters, QpResolver, QpDetails, readiness=_qp_readiness))

#: The built-in resolvers (the registry may hold more: :func:`resolver_names`).
RESOLVER_NAMES = resolver_names()

__all__ = [
    "Diagnostics", "GpmDetails", "GpmParameters", "GpmResolver", "ParameterError", "PinvParameters", "PinvResolver",
    "QpDetails", "QpParameters", "QpResolver", "RESOLVER_NAMES", "Resolution", "ResolveResult", "Resolver",
    "ResolverSpec", "Status", "UnknownResolverError", "VelocityTask", "make_resolver", "register", "resolve",
    "resolver_names", "resolver_spec", "unregister",
]
