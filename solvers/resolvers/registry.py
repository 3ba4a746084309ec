"""The resolver registry of the numerics: name -> parameters type, factory, details type.

A resolver is one module (its parameter dataclass, its details dataclass and the resolver class)
plus one :func:`register` call. Everything that needs to know which resolvers exist asks this
registry: :func:`make_resolver` (simulation, CLI, benchmarks), the service's translation of wire
blocks into parameters, its readiness probe and its metrics. Nothing here knows of HTTP: the wire
side of a resolver (its request block and its details block) is registered with
:func:`schemas.resolvers.register_wire`, and the application layer (:mod:`service.resolvers`)
binds the two by name. docs/resolvers.md explains why the registry is split that way.

Conventions every entry follows, so that the callers need no per-resolver code:

* ``parameters()`` (no arguments) gives the resolver's defaults; its fields carry the wire block's
  field names; it raises :class:`ParameterError` (a ``ValueError`` naming the field) for bad values.
* ``factory(parameters)`` builds a resolver whose ``resolve(task)`` returns a
  :class:`~.base.Resolution` with ``details`` an instance of ``details`` (or None).
* A details type may have a ``fallbacks`` sequence (what was tried and rejected before the
  answer): the service counts it in its metrics, and readiness reports a variant that fell back.
* ``readiness()`` names the variants a readiness probe should try, label -> parameters (for
  the QP: one per installed backend, fallbacks disabled).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any


class UnknownResolverError(ValueError):
    """No resolver of that name is registered."""


class ParameterError(ValueError):
    """A parameter value is invalid: ``field`` names the parameter (``backend``, ``solver``, ...),
    ``message`` says what is wrong; ``owner`` (the dataclass) only prefixes the text."""

    def __init__(self, field: str, message: str, owner: str = ""):
        super().__init__(f"{owner}.{field}: {message}" if owner else f"{field}: {message}")
        self.field = field
        self.message = message


@dataclass(frozen=True)
class ResolverSpec:
    """One registered resolver.

    Attributes:
        name: the resolver's name, as requests and results carry it (``"gpm"``).
        parameters: the frozen parameter dataclass; ``parameters()`` is the default set.
        factory: ``factory(parameters)`` -> a resolver (an object with ``name`` and ``resolve``).
        details: the dataclass of ``Resolution.details``, or None when the resolver has none.
        readiness: ``readiness()`` -> label -> parameters for the readiness probe; None: the
            defaults, under the resolver's own name.
    """

    name: str
    parameters: type
    factory: Callable[[Any], Any]
    details: type | None = None
    readiness: Callable[[], Mapping[str, Any]] | None = None

    def build(self, parameters: Any = None):
        """The resolver for ``parameters`` (None: the defaults)."""
        return self.factory(self.parameters() if parameters is None else parameters)

    def readiness_variants(self) -> dict[str, Any]:
        """Label -> parameters of every variant a readiness probe should try."""
        if self.readiness is None:
            return {self.name: self.parameters()}
        return dict(self.readiness())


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


def resolver_names() -> tuple[str, ...]:
    """Registered resolvers, in registration order."""
    return tuple(_SPECS)


def make_resolver(name: str, parameters: Any = None):
    """A resolver by name with its parameter dataclass (or None for the defaults)."""
    return resolver_spec(name).build(parameters)
