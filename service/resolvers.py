"""Resolvers for requests: a wire choice becomes a resolver, a resolver's details become JSON.

One registry (:mod:`solvers.parameters.registry`) names every resolver with its parameter and
details dataclasses; the wire blocks are derived from those dataclasses (:mod:`schemas.resolvers`),
so a block's fields are the dataclass's fields and ``build(spec.parameters, block)`` turns one
into the other (nested blocks into nested dataclasses). Everything here is generic over the
registry: no per-resolver code.

:func:`check_bindings` (called when the app is built) refuses a resolver registered after the
request models were built: the routes would not accept it.
"""

from __future__ import annotations

import dataclasses
from functools import lru_cache

from schemas.resolvers import wire_resolver, wire_resolvers
from solvers.parameters import ParameterError, resolver_names, resolver_spec
from solvers.parameters.fields import build
from solvers.resolvers import Resolver

from .problems import ServiceError

#: The parameter field that the service fills with its own limit on its routes when left null.
TIME_LIMIT_FIELD = "time_limit_s"


def check_bindings() -> None:
    """Every registered resolver is on the wire (raises ``RuntimeError``)."""
    late = set(resolver_names()) - set(wire_resolvers())
    if late:
        raise RuntimeError(f"resolvers registered after the request models were built: {sorted(late)}; register "
                           "them before importing schemas.resolve or schemas.simulation")


@lru_cache(maxsize=64)
def _takes_time_limit(spec) -> bool:
    return any(f.name == TIME_LIMIT_FIELD for f in dataclasses.fields(spec.parameters))


def parameters_of(name: str, block, time_limit: float | None = None):
    """The solver's parameter dataclass for a wire ``block`` (None: the defaults, or None when
    nothing is to be set). ``time_limit`` (s) replaces an unset ``time_limit_s``: the resolve
    routes run on the event loop, where one slow solve would stall every other client."""
    spec = resolver_spec(name)
    values = {} if block is None else block.model_dump()
    if time_limit is not None and _takes_time_limit(spec) and values.get(TIME_LIMIT_FIELD) is None:
        values[TIME_LIMIT_FIELD] = time_limit
    if block is None and not values:
        return None
    return build(spec.parameters, values)


def block_of(choice):
    """The parameter block a resolver choice carries for its own resolver (None when absent)."""
    name = choice.resolver
    return getattr(choice, name, None) if wire_resolver(name).parameters is not None else None


def parameters_for(choice, time_limit: float | None = None):
    """:func:`parameters_of` for a resolver choice (a request, a compare entry, a sweep variant)."""
    return parameters_of(choice.resolver, block_of(choice), time_limit)


@lru_cache(maxsize=256)
def _cached_resolver(name: str, parameters) -> Resolver:
    return resolver_spec(name).build(parameters)


@lru_cache(maxsize=16)
def _default_resolver(name: str, time_limit: float | None) -> Resolver:
    """The resolver of a request with no parameter block: the common case of /v1/resolve, looked
    up without building (and hashing) a parameter dataclass first."""
    return resolver_spec(name).build(parameters_of(name, None, time_limit))


def resolver_for(choice, field_prefix: str = "", time_limit: float | None = None) -> Resolver:
    """Build (or reuse: parameter dataclasses are frozen, hence hashable) the requested resolver.

    Bad parameters are a 422 naming the field (``qp.solver``), a resolver whose dependency is
    missing a 503 naming ``resolver``.
    """
    name = choice.resolver
    block = block_of(choice)
    try:
        if time_limit is not None and not _takes_time_limit(resolver_spec(name)):
            time_limit = None  # one cache entry for a resolver without a time limit, whatever the server's
        if block is None:
            return _default_resolver(name, time_limit)
        return _cached_resolver(name, parameters_of(name, block, time_limit))
    except ImportError as exc:
        raise ServiceError(503, f"resolver {name!r} is not available on this server ({exc.name})",
                           field=f"{field_prefix}resolver", code="resolver_unavailable") from None
    except ParameterError as exc:
        raise ServiceError(422, exc.message, field=f"{field_prefix}{name}.{exc.field}", code="invalid_parameters") from None
    except ValueError as exc:  # other checks of the solver dataclasses
        raise ServiceError(422, str(exc), field=f"{field_prefix}{name}", code="invalid_parameters") from None


@lru_cache(maxsize=64)
def _wire_renames(name: str) -> tuple[tuple[str, str], ...]:
    """(attribute, wire key) of the details fields whose wire name differs (``lambda_`` -> ``lambda``)."""
    model = wire_resolver(name).details
    return tuple((attribute, field.alias) for attribute, field in model.model_fields.items()
                 if field.alias and field.alias != attribute)


def details_to_wire(name: str, details):
    """A resolver's details dataclass as the JSON value of ``diagnostics.<name>`` (None: none)."""
    if details is None:
        return None
    renames = _wire_renames(name)
    if not renames:
        return details  # orjson writes the dataclass (nested ones included) under its field names
    values = {f.name: getattr(details, f.name) for f in dataclasses.fields(details)}
    for attribute, key in renames:
        values[key] = values.pop(attribute)
    return values


@lru_cache(maxsize=1)
def _no_details() -> dict:
    return {name: None for name, entry in wire_resolvers().items() if entry.details is not None}


def detail_blocks(name: str, details) -> dict:
    """``diagnostics``' details entries: every resolver's block, null but the one that ran."""
    blocks = dict(_no_details())
    if details is not None:
        blocks[name] = details_to_wire(name, details)
    return blocks


def fallback_count(details) -> int:
    """How many alternatives were tried and rejected before the answer (a details ``fallbacks``)."""
    return len(getattr(details, "fallbacks", ()) or ())
