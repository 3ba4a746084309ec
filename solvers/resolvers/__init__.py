"""Redundancy resolvers behind one interface, selected by name through one registry.

``pinv`` (J^+ x_dot, the baseline), ``gpm`` (the paper, eqs. 8-11) and ``qp`` (slack QP) are
registered with their parameters and details in :mod:`solvers.parameters` (the registry lives
there, importable without numerics). Build one with :func:`make_resolver` and run it through
:func:`resolve`, which adds the common diagnostics. A new resolver is one module (parameters,
details, resolver class) and one :func:`register` call: CONTRIBUTING.md has the recipe.
"""

from __future__ import annotations

from .. import parameters
from ..parameters import *  # noqa: F403 - the registry and the parameter types are this package's face too
from .base import Diagnostics, ResolveResult, resolve
from .gpm import GpmResolver
from .pinv import PinvResolver
from .qp import QpResolver
from .task import Resolution, Resolver, Status, VelocityTask

#: The built-in resolvers (the registry may hold more: :func:`resolver_names`).
RESOLVER_NAMES = ("pinv", "gpm", "qp")

__all__ = [
    *parameters.__all__, "Diagnostics", "GpmResolver", "PinvResolver", "QpResolver", "RESOLVER_NAMES", "Resolution",
    "ResolveResult", "Resolver", "Status", "VelocityTask", "resolve",
]
