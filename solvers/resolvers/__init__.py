"""Redundancy resolvers behind one interface, selected by name.

``pinv`` (J^+ x_dot, the baseline), ``gpm`` (the paper, eqs. 8-11) and ``qp`` (slack QP). Build one
with :func:`make_resolver` and run it through :func:`resolve`, which adds the common diagnostics.
"""

from __future__ import annotations

from typing import Any

from .base import Diagnostics, Resolution, ResolveResult, Resolver, Status, VelocityTask, resolve
from .gpm import GpmParameters, GpmResolver
from .pinv import PinvParameters, PinvResolver

RESOLVER_NAMES = ("pinv", "gpm", "qp")


class UnknownResolverError(ValueError):
    pass


def make_resolver(name: str, parameters: Any = None) -> Resolver:
    """A resolver by name with its parameter dataclass (or None for the defaults)."""
    if name == "pinv":
        return PinvResolver(parameters)
    if name == "gpm":
        return GpmResolver(parameters)
    if name == "qp":
        from .qp import QpResolver  # heavier imports (solver backends) only when used

        return QpResolver(parameters)
    raise UnknownResolverError(f"unknown resolver {name!r}; choose one of {', '.join(RESOLVER_NAMES)}")


__all__ = [
    "Diagnostics", "GpmParameters", "GpmResolver", "PinvParameters", "PinvResolver", "RESOLVER_NAMES",
    "Resolution", "ResolveResult", "Resolver", "Status", "UnknownResolverError", "VelocityTask",
    "make_resolver", "resolve",
]
