"""One definition per parameter: a dataclass field with its bounds and its words.

A resolver's parameters are a frozen dataclass whose fields are declared with :func:`parameter`:

    margin: float = parameter(0.5, "Floors sit at v_s (1 + margin), dimensionless.", ge=0.0, le=10.0)

The declaration is the only one: :func:`check` (called from ``__post_init__``) enforces it in
Python, raising :class:`ParameterError` naming the field, and the wire models derive the JSON
block with the same bounds and description from it (:func:`schemas.resolvers.wire_model`).
Field types are plain: ``float``, ``int``, ``bool``, ``str``, a ``Literal`` of choices, ``X | None``,
a tuple of choices, or a nested parameter dataclass (a sub-block on the wire).

This module imports no numerics: the wire models and the client import it.
"""

from __future__ import annotations

import dataclasses
import math
import operator
import typing
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

#: The metadata key of a :func:`parameter` field.
PARAMETER = "stribeck_parameter"


class ParameterError(ValueError):
    """A parameter value is invalid: ``field`` names it (``margin``, ``preview.step``), ``message``
    says what is wrong; ``owner`` (the dataclass) only prefixes the text."""

    def __init__(self, field: str, message: str, owner: str = ""):
        super().__init__(f"{owner}.{field}: {message}" if owner else f"{field}: {message}")
        self.field = field
        self.message = message


@dataclass(frozen=True)
class ParameterSpec:
    """What :func:`parameter` records about one field (see its arguments)."""

    description: str
    ge: float | None = None
    gt: float | None = None
    le: float | None = None
    lt: float | None = None
    alias: str | None = None
    wire: bool = True
    max_length: int | None = None


def parameter(default: Any, description: str, *, ge: float | None = None, gt: float | None = None,
              le: float | None = None, lt: float | None = None, alias: str | None = None, wire: bool = True,
              max_length: int | None = None) -> Any:
    """A dataclass field with its default, its description and its bounds.

    ``ge``/``gt``/``le``/``lt`` bound a number (every number must also be finite); ``alias`` is the
    wire name when it differs (``lambda`` for ``lambda_``); ``wire=False`` keeps the field off the
    wire (the service sets it itself); ``max_length`` bounds a tuple. A nested dataclass default
    is given as the class: its default instance is made per field.
    """
    spec = ParameterSpec(description, ge, gt, le, lt, alias, wire, max_length)
    if isinstance(default, type) and dataclasses.is_dataclass(default):
        return dataclasses.field(default_factory=default, metadata={PARAMETER: spec})
    return dataclasses.field(default=default, metadata={PARAMETER: spec})


def detail(description: str, *, alias: str | None = None, default: Any = dataclasses.MISSING) -> Any:
    """A field of a details dataclass (what a resolver reports) with its description: the wire
    model of ``diagnostics.<resolver>`` derives from it. Details are not checked: the resolver
    writes them."""
    return dataclasses.field(default=default, metadata={PARAMETER: ParameterSpec(description, alias=alias)})


def listed(description: str) -> Any:
    """A details field holding a list (empty by default)."""
    return dataclasses.field(default_factory=list, metadata={PARAMETER: ParameterSpec(description)})


def build(cls: type, values: dict[str, Any]) -> Any:
    """An instance of the parameter dataclass ``cls`` from a dict (a wire block's values), nested
    dicts becoming the nested dataclasses; a :class:`ParameterError` of a nested one names its
    field from the top (``preview.horizon``)."""
    changes = dict(values)
    for f, _, kind in declared(cls):
        nested = _base_type(kind)
        if dataclasses.is_dataclass(nested) and isinstance(changes.get(f.name), dict):
            try:
                changes[f.name] = build(nested, changes[f.name])
            except ParameterError as exc:
                raise ParameterError(f"{f.name}.{exc.field}", exc.message, cls.__name__) from None
    return cls(**changes)


def _base_type(kind: Any) -> Any:
    options = typing.get_args(kind) if typing.get_origin(kind) in (typing.Union, _UnionType) else (kind,)
    return next(option for option in options if option is not type(None))


@lru_cache(maxsize=None)
def declared(cls: type) -> tuple[tuple[dataclasses.Field, ParameterSpec, Any], ...]:
    """(field, spec, resolved type) of every :func:`parameter` field of ``cls``, in order."""
    hints = typing.get_type_hints(cls)
    return tuple((f, f.metadata[PARAMETER], hints[f.name]) for f in dataclasses.fields(cls) if PARAMETER in f.metadata)


def check(instance: Any) -> None:
    """Enforce the declarations of ``instance``'s fields: raise :class:`ParameterError` naming the
    first field that breaks one; store numbers as plain floats (a numpy scalar would make every
    arithmetic step of the closed forms a numpy one) and sequences as tuples."""
    owner = type(instance).__name__
    for f, spec, kind in declared(type(instance)):
        value = getattr(instance, f.name)
        checked = _checked(f.name, value, spec, kind, owner)
        if checked is not value:
            object.__setattr__(instance, f.name, checked)


def _checked(name: str, value: Any, spec: ParameterSpec, kind: Any, owner: str) -> Any:
    if value is None:
        if kind is type(None) or type(None) in typing.get_args(kind):
            return None
        raise ParameterError(name, "must not be null", owner)
    kind = _base_type(kind)
    origin = typing.get_origin(kind)
    if origin is typing.Literal:
        return _choice(name, value, typing.get_args(kind), owner)
    if origin is tuple:
        return _choices(name, value, typing.get_args(kind)[0], spec, owner)
    if dataclasses.is_dataclass(kind):
        if not isinstance(value, kind):
            raise ParameterError(name, f"must be a {kind.__name__}, got {type(value).__name__}", owner)
        return value
    if kind is float or kind is int:
        return _number(name, value, spec, kind, owner)
    if kind is bool and not isinstance(value, bool) or kind is str and not isinstance(value, str):
        raise ParameterError(name, f"must be a {kind.__name__}, got {value!r}", owner)
    if kind is str and not 0 < len(value) <= (spec.max_length or len(value)):
        raise ParameterError(name, f"must have 1 to {spec.max_length or len(value)} characters, got {len(value)}", owner)
    return value


def _number(name: str, value: Any, spec: ParameterSpec, kind: type, owner: str) -> float | int:
    if isinstance(value, bool) or not isinstance(value, (int, float)) and not hasattr(value, "__float__"):
        raise ParameterError(name, f"must be a number, got {value!r}", owner)
    number = float(value)
    if not math.isfinite(number):
        raise ParameterError(name, f"must be finite, got {value!r}", owner)
    for bound, words, holds in ((spec.ge, ">=", operator.ge), (spec.gt, ">", operator.gt),
                                (spec.le, "<=", operator.le), (spec.lt, "<", operator.lt)):
        if bound is not None and not holds(number, bound):
            raise ParameterError(name, f"must be {words} {bound:g}, got {value!r}", owner)
    if kind is int:
        if number != int(number):
            raise ParameterError(name, f"must be an integer, got {value!r}", owner)
        return int(number) if type(value) is not int else value
    return number if type(value) is not float else value


def _choice(name: str, value: Any, choices: tuple, owner: str) -> Any:
    if value not in choices:
        raise ParameterError(name, f"must be one of {', '.join(map(str, choices))}, got {value!r}", owner)
    return value


def _choices(name: str, value: Any, item: Any, spec: ParameterSpec, owner: str) -> tuple:
    if isinstance(value, (str, bytes)) or not hasattr(value, "__iter__"):
        raise ParameterError(name, f"must be a list, got {value!r}", owner)
    values = tuple(value)
    if spec.max_length is not None and len(values) > spec.max_length:
        raise ParameterError(name, f"must have at most {spec.max_length} entries, got {len(values)}", owner)
    choices = typing.get_args(item) if typing.get_origin(item) is typing.Literal else None
    for entry in values:
        if choices is not None:
            _choice(name, entry, choices, owner)
    return values if not isinstance(value, tuple) else value


_UnionType = type(int | None)
