"""The resolver registry: name -> parameters, details, factory. One entry is one resolver.

Everything that needs to know which resolvers exist asks this registry: the wire models derive
each resolver's request block and details block from its dataclasses (:mod:`schemas.resolvers`),
the simulator, the CLI, the benchmarks and the service build resolvers with :func:`make_resolver`,
the readiness probe tries :meth:`ResolverSpec.readiness_variants`. Adding a resolver is its
module and one :func:`register` call (CONTRIBUTING.md), before the wire models are first built.

This module imports no numerics: a factory may be given as an import path (``"package.module:Class"``),
loaded on first use, so the wire models and the client read the registry without the solvers.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from .fields import ParameterError


class UnknownResolverError(ValueError):
    """No resolver of that name is registered."""


@dataclass(frozen=True)
class ResolverSpec:
    """One registered resolver.

    Attributes:
        name: the resolver's name, as requests and results carry it (``"gpm"``).
        description: one line, shown on the wire (the ``resolver`` field of its request variant).
        parameters: the frozen parameter dataclass (:mod:`.fields`); ``parameters()`` is the default set.
        factory: ``factory(parameters)`` -> a resolver (an object with ``name`` and ``resolve``), or
            the import path of that callable.
        details: the dataclass of ``Resolution.details``, or None when the resolver has none.
        readiness: ``readiness()`` -> label -> parameters for the readiness probe (or its import
            path); None: the defaults, under the resolver's own name.
        window_blend: the ramp (s) a scenario gives this resolver before t1 and after t2 when it
            sets none itself (:func:`solvers.stepping.window_weights`); 0 is the paper's switch.
    """

    name: str
    description: str
    parameters: type
    factory: Callable[[Any], Any] | str
    details: type | None = None
    readiness: Callable[[], Mapping[str, Any]] | str | None = None
    window_blend: float = 0.0

    def build(self, parameters: Any = None):
        """The resolver for ``parameters`` (None: the defaults)."""
        return _loaded(self.factory)(self.parameters() if parameters is None else parameters)

    def readiness_variants(self) -> dict[str, Any]:
        """Label -> parameters of every variant a readiness probe should try."""
        if self.readiness is None:
            return {self.name: self.parameters()}
        return dict(_loaded(self.readiness)())


def _loaded(target):
    if not isinstance(target, str):
        return target
    module, _, attribute = target.partition(":")
    return getattr(importlib.import_module(module), attribute)


_SPECS: dict[str, ResolverSpec] = {}


def register(spec: ResolverSpec) -> ResolverSpec:
    """Add ``spec`` (or replace the entry of the same name) and return it."""
    _SPECS[spec.name] = spec
    return spec


def unregister(name: str) -> None:
    """Remove a resolver (tests that registered a toy one clean up with this)."""
    _SPECS.pop(name, None)


def resolver_spec(name: str) -> ResolverSpec:
    try:
        return _SPECS[name]
    except KeyError:
        raise UnknownResolverError(f"unknown resolver {name!r}; choose one of {', '.join(_SPECS)}") from None


def resolver_specs() -> dict[str, ResolverSpec]:
    """Every registered resolver by name, in registration order."""
    return dict(_SPECS)


def resolver_names() -> tuple[str, ...]:
    """Registered resolvers, in registration order."""
    return tuple(_SPECS)


def make_resolver(name: str, parameters: Any = None):
    """A resolver by name with its parameter dataclass (or None for the defaults)."""
    return resolver_spec(name).build(parameters)


__all__ = ["ParameterError", "ResolverSpec", "UnknownResolverError", "make_resolver", "register", "resolver_names",
           "resolver_spec", "resolver_specs", "unregister"]
