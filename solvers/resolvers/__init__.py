"""Redundancy resolvers behind one interface, selected by name through one registry.

``pinv`` (J^+ x_dot, the baseline), ``gpm`` (the paper, eqs. 8-11) and ``qp`` (slack QP) are
registered with their parameters and details in :mod:`solvers.parameters` (the registry lives
there, importable without numerics). Build one with :func:`make_resolver` and run it through
:func:`resolve`, which adds the common diagnostics. A new resolver is one module (parameters,
details, resolver class) and one :func:`register` call: CONTRIBUTING.md has the recipe.
"""

from __future__ import annotations

from ..parameters import (
    GpmDetails,
    GpmParameters,
    ParameterError,
    PinvParameters,
    QpDetails,
    QpParameters,
    ResolverSpec,
    UnknownResolverError,
    make_resolver,
    register,
    resolver_names,
    resolver_spec,
    unregister,
)
from .base import Diagnostics, Resolution, ResolveResult, Resolver, Status, VelocityTask, resolve
from .gpm import GpmResolver
from .pinv import PinvResolver
from .qp import QpResolver

#: The built-in resolvers (the registry may hold more: :func:`resolver_names`).
RESOLVER_NAMES = ("pinv", "gpm", "qp")

__all__ = [
    "Diagnostics", "GpmDetails", "GpmParameters", "GpmResolver", "ParameterError", "PinvParameters", "PinvResolver",
    "QpDetails", "QpParameters", "QpResolver", "RESOLVER_NAMES", "Resolution", "ResolveResult", "Resolver",
    "ResolverSpec", "Status", "UnknownResolverError", "VelocityTask", "make_resolver", "register", "resolve",
    "resolver_names", "resolver_spec", "unregister",
]
