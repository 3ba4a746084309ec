"""Resolver choice on the wire: each resolver's request block and details block, derived.

A request names its ``resolver`` and may carry the block for that resolver under the same name:
``{"resolver": "gpm", "gpm": {"lambda": -1.0}}``. Every model that carries such a choice (a
resolve request, a simulation, a compare entry, a stream's opening frame) is a *discriminated
union* on ``resolver``: one variant per registered resolver, built by :func:`choice_union`, so the
OpenAPI document shows a ``discriminator`` with one mapping entry per resolver, and a block for
another resolver is an error, not silently ignored.

The blocks are not declared here: :func:`wire_model` derives each from the resolver's parameter
dataclass (its fields, defaults, bounds and descriptions: :mod:`solvers.parameters.fields`), and
the ``diagnostics.<resolver>`` block from its details dataclass, for every resolver in the
registry (:mod:`solvers.parameters.registry`). That package imports no numerics, and neither does
this one. A resolver must be registered before the first union is built (importing
:mod:`schemas.resolve` or :mod:`schemas.simulation` builds them).
"""

from __future__ import annotations

import dataclasses
import typing
from dataclasses import dataclass
from functools import lru_cache
from typing import Annotated, Any, Literal, Union

from pydantic import Discriminator, Field, Tag, create_model

from solvers.parameters import resolver_specs
from solvers.parameters.fields import declared

from .common import ONE_OR_PER_JOINT_TAGS, WireModel


@dataclass(frozen=True)
class WireResolver:
    """The wire side of one resolver.

    Attributes:
        name: the ``resolver`` value (the union's tag) and the name of its block.
        description: one line for the ``resolver`` field of its variant.
        parameters: the block's model (``{"gpm": {...}}``), or None when the resolver takes none.
        details: the model of ``diagnostics.<name>`` in a resolve response, or None.
    """

    name: str
    description: str
    parameters: type[WireModel] | None = None
    details: type[WireModel] | None = None


def wire_name(cls: type) -> str:
    """The wire model's name of a dataclass: ``QpParameters`` -> ``QpParams``, others unchanged."""
    name = cls.__name__
    return name.removesuffix("Parameters") + "Params" if name.endswith("Parameters") else name


@lru_cache(maxsize=None)
def wire_model(cls: type, output: bool = False) -> type[WireModel] | None:
    """The wire model of a parameter dataclass (``output=False``: a request block, bounds
    enforced) or of a details dataclass (``output=True``: a response block, where a non-finite
    number is null). None for a dataclass with no wire field (pinv's parameters)."""
    fields: dict[str, Any] = {}
    for f, spec, kind in declared(cls):
        if spec.wire:
            fields[f.name] = (_wire_type(kind, output), _output_field(f, spec) if output else _input_field(f, spec, kind))
    if not fields:
        return None
    return create_model(wire_name(cls), __base__=WireModel, __doc__=(cls.__doc__ or "").strip(), **fields)


def _input_field(f: dataclasses.Field, spec, kind: Any):
    bounds = {key: getattr(spec, key) for key in ("ge", "gt", "le", "lt") if getattr(spec, key) is not None}
    if _base(kind) is float:
        bounds["allow_inf_nan"] = False
    if spec.max_length is not None:
        bounds["max_length"] = spec.max_length
        if _base(kind) is str:
            bounds["min_length"] = 1
    if f.default_factory is not dataclasses.MISSING:  # a nested parameter block: its own defaults
        default = {"default_factory": wire_model(f.default_factory)}
    else:
        default = {"default": list(f.default) if isinstance(f.default, tuple) else f.default}
    return Field(**default, alias=spec.alias, description=spec.description, **bounds)


def _output_field(f: dataclasses.Field, spec):
    if f.default is not dataclasses.MISSING:
        return Field(f.default, alias=spec.alias, description=spec.description)
    if f.default_factory is not dataclasses.MISSING:
        return Field(default_factory=f.default_factory, alias=spec.alias, description=spec.description)
    return Field(alias=spec.alias, description=spec.description)


def _base(kind: Any) -> Any:
    """``X`` of ``X | None``."""
    options = [option for option in typing.get_args(kind) if option is not type(None)]
    return options[0] if typing.get_origin(kind) in (Union, _UnionType) and len(options) == 1 else kind


def _wire_type(kind: Any, output: bool) -> Any:
    base = _base(kind)
    nullable = base is not kind
    if typing.get_origin(base) in (tuple, list):
        wire = list[_wire_type(typing.get_args(base)[0], output)]
    elif dataclasses.is_dataclass(base):
        wire = wire_model(base, output)
    elif base is float and output:
        wire, nullable = float, True  # a non-finite value leaves as null
    else:
        wire = base
    return wire | None if nullable else wire


_UnionType = type(int | None)


@lru_cache(maxsize=1)
def _wire_entries() -> dict[str, WireResolver]:
    return {name: WireResolver(name, spec.description, wire_model(spec.parameters),
                               None if spec.details is None else wire_model(spec.details, output=True))
            for name, spec in resolver_specs().items()}


def wire_resolvers() -> dict[str, WireResolver]:
    """Every registered resolver's wire entry by name, in registration order; fixed at the first
    call (the request models are built from it)."""
    return dict(_wire_entries())


def wire_resolver(name: str) -> WireResolver:
    return _wire_entries()[name]


def _variant(host: type[WireModel], prefix: str, entry: WireResolver, default: bool = False) -> type[WireModel]:
    description = f"{entry.description} The default when resolver is omitted." if default else entry.description
    resolver = Field(entry.name, description=description) if default else Field(description=description)
    fields: dict[str, Any] = {"resolver": (Literal[entry.name], resolver)}
    if entry.parameters is not None:
        fields[entry.name] = (
            entry.parameters | None,
            Field(None, description=f"Parameters of {entry.name!r}; missing: its defaults."),
        )
    name = prefix + entry.name.title().replace("_", "")
    return create_model(name, __base__=host, __module__=host.__module__, __doc__=host.__doc__, **fields)


def choice_union(host: type[WireModel], prefix: str, default: str | None = None) -> Any:
    """``host``'s fields plus a resolver choice, as a discriminated union on ``resolver``.

    One variant per registered resolver, named ``prefix`` + the resolver's name (``ResolveRequestGpm``),
    each with ``resolver`` fixed to that name and the optional block of that resolver.

    With ``default`` (a registered name) ``resolver`` may be omitted and means ``default``: that
    variant's ``resolver`` has the default, and the union is told apart by a callable discriminator
    (the ``resolver`` given, else ``default``). Its JSON schema is then a ``oneOf`` without an OpenAPI
    ``discriminator`` (which requires the tag in every body), and it is still exact: a body without
    ``resolver`` matches the default's variant only, since every other one requires its tag.
    """
    entries = _wire_entries()
    if default is None:
        variants = tuple(_variant(host, prefix, entry) for entry in entries.values())
        return Annotated[Union[variants], Field(discriminator="resolver")]
    if default not in entries:
        raise ValueError(f"default resolver {default!r} is not registered")
    tagged = tuple(Annotated[_variant(host, prefix, entry, entry.name == default), Tag(entry.name)]
                   for entry in entries.values())
    return Annotated[Union[tagged], Discriminator(_resolver_or(default))]


def _resolver_or(default: str):
    """The tag of a body: its ``resolver`` (any value: an unknown one is ``union_tag_invalid``), else ``default``."""
    def tag(value: Any) -> Any:
        if isinstance(value, dict):
            return value.get("resolver", default)
        return getattr(value, "resolver", default)

    return tag


def _message_for_another_block(block: str, resolver: Any) -> str:
    return (f"a {block!r} parameter block was given but resolver is {resolver!r}; "
            "send only the block named like the resolver")


def client_errors(errors: list[dict], root_is_choice: bool) -> list[dict]:
    """pydantic's errors for a body holding resolver choices, located as the client wrote the body.

    pydantic puts the union's tag into an error's location (``("gpm", "q", 3)`` for ``q[3]`` of a
    gpm request): it is dropped. It sits where a choice is: at the start of the location when the
    body itself is a choice (``root_is_choice``), or right after a list index (``requests[2]``,
    ``resolvers[0]``). A missing or unknown ``resolver`` is reported at that field, and a block of
    another resolver says so. The tag of a one-value-or-per-joint field (:func:`schemas.common.one_or_per_joint`)
    is dropped as well: ``stribeck_velocity[3]``, not ``stribeck_velocity.per joint[3]``.
    """
    names = _wire_entries().keys()
    out = []
    for error in errors:
        loc, kind = [part for part in error.get("loc", ()) if part not in ONE_OR_PER_JOINT_TAGS], error.get("type")
        error = dict(error)
        tag, at = None, 0
        for i, part in enumerate(loc):
            if isinstance(part, str) and part in names and (i > 0 and isinstance(loc[i - 1], int) or i == 0 and root_is_choice):
                tag, at = loc.pop(i), i
                break
        if kind == "union_tag_not_found":
            loc.append("resolver")
            error.update(type="missing", msg="Field required")
        elif kind == "union_tag_invalid":
            loc.append("resolver")
            choices = [repr(name) for name in names]
            error.update(type="literal_error", msg=f"Input should be {', '.join(choices[:-1])} or {choices[-1]}")
        elif kind == "extra_forbidden" and tag is not None and len(loc) == at + 1 and loc[at] in names:
            error.update(type="value_error", msg=_message_for_another_block(loc[-1], tag))
        error["loc"] = tuple(loc)
        out.append(error)
    return out


#: The wire blocks of the built-in resolvers, by the names the OpenAPI document gives them.
GpmParams = wire_resolver("gpm").parameters
QpParams = wire_resolver("qp").parameters
GpmDetails = wire_resolver("gpm").details
QpDetails = wire_resolver("qp").details
