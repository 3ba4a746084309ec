"""JSON request bodies parsed and validated in one pass by pydantic-core, straight from bytes.

FastAPI's own body handling decodes JSON with the stdlib and then validates the resulting dict, in
Python mode; ``model_validate_json`` does both in one pass, about twice as fast, and validates in
JSON mode. Routes take the ``Request``, call :func:`parse_body`, and declare their body for the
OpenAPI document with :func:`json_body`. Errors keep FastAPI's locations (``("body", "q", 3)``)
and go through the same problem-details handler.

A key that appears twice in one object is a 422 naming it (``qp.margin``): JSON parsers disagree
on which of the two wins (pydantic takes the last), so a body that means two things to two readers
is refused, not guessed at. The check is a second, stdlib parse of a body that validated, a few
microseconds for a resolve.
"""

from __future__ import annotations

import json
import unicodedata
from typing import Any, TypeVar

from fastapi import Request
from fastapi.exceptions import RequestValidationError
from pydantic import BaseModel, RootModel, ValidationError
from starlette.requests import ClientDisconnect

from schemas.resolvers import client_errors

from .problems import ServiceError

Model = TypeVar("Model", bound=BaseModel)

#: Models named by ``json_body``: FastAPI does not see a body it does not parse, so
#: :func:`add_body_schemas` puts their schemas in the OpenAPI document's ``components``.
BODY_MODELS: dict[str, type[BaseModel]] = {}


def json_body(model: type[BaseModel], description: str | None = None) -> dict[str, Any]:
    """``openapi_extra`` of a route whose body is ``model`` as JSON (parsed by :func:`parse_body`)."""
    BODY_MODELS[model.__name__] = model
    body: dict[str, Any] = {
        "required": True,
        "content": {"application/json": {"schema": {"$ref": f"#/components/schemas/{model.__name__}"}}},
    }
    if description:
        body["description"] = description
    return {"requestBody": body}


def add_body_schemas(schema: dict[str, Any]) -> None:
    """Add the schemas of :data:`BODY_MODELS` (and the models they use) to an OpenAPI document."""
    components = schema.setdefault("components", {}).setdefault("schemas", {})
    for model in BODY_MODELS.values():
        model_schema = model.model_json_schema(ref_template="#/components/schemas/{model}")
        for name, sub in model_schema.pop("$defs", {}).items():
            components.setdefault(name, sub)
        components.setdefault(model.__name__, model_schema)


def _is_json(content_type: str) -> bool:
    media = content_type.split(";", 1)[0].strip().lower()
    return media == "application/json" or (media.startswith("application/") and media.endswith("+json"))


async def parse_body(request: Request, model: type[Model]) -> Model:
    """The validated body. A :class:`~pydantic.RootModel` body (a discriminated union on
    ``resolver``) is returned as the variant it holds; errors are located as the client wrote the
    body (:func:`schemas.resolvers.client_errors`)."""
    content_type = request.headers.get("content-type")
    if content_type is not None and not _is_json(content_type):
        raise ServiceError(415, "content type must be application/json", field="body", code="content_type")
    try:
        raw = await request.body()
    except ClientDisconnect:
        raise ServiceError(400, "client disconnected before the body was complete", field="body",
                           code="disconnected") from None
    union = issubclass(model, RootModel)
    try:
        body = model.model_validate_json(raw)
    except ValidationError as exc:
        errors = client_errors(exc.errors(include_url=False, include_input=False), root_is_choice=union)
        for error in errors:
            error["loc"] = ("body", *error["loc"])
        raise RequestValidationError(errors) from None
    duplicate = duplicate_key(raw)
    if duplicate is not None:
        message = "duplicate key: each key may appear once in an object"
        raise RequestValidationError([{"type": "duplicate_key", "loc": ("body", *duplicate), "msg": message}])
    return body.root if union else body


class _Repeats(dict):
    """An object of a body in which ``key`` appears more than once."""

    key: str


def duplicate_key(raw: bytes | str) -> tuple[str | int, ...] | None:
    """The location of the first key repeated in an object of the JSON text ``raw`` (as
    ``("qp", "margin")``, ``("requests", 2, "q")``), or None. ``raw`` must be valid JSON."""
    found = []

    def pairs(items: list[tuple[str, Any]]) -> dict:
        obj = dict(items)
        if len(obj) == len(items):
            return obj
        seen: set[str] = set()
        repeats = _Repeats(obj)
        repeats.key = next(key for key, _ in items if key in seen or seen.add(key))
        found.append(repeats)
        return repeats

    tree = json.loads(raw, object_pairs_hook=pairs)
    return _path_to_repeat(tree) if found else None


def _path_to_repeat(node: Any) -> tuple[str | int, ...] | None:
    if isinstance(node, _Repeats):
        return (node.key,)
    children = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
    for name, child in children:
        below = _path_to_repeat(child)
        if below is not None:
            return (name, *below)
    return None


#: Unicode categories a label may not hold: controls (NUL, tab, newlines, ESC, DEL, C1), format
#: characters (bidirectional overrides, zero-width spaces) and line/paragraph separators. Labels go
#: into CSV cells, terminals and figures, where these rewrite what a reader sees.
_CONTROL_CATEGORIES = frozenset({"Cc", "Cf", "Zl", "Zp"})


def reject_control_characters(value: str, field: str) -> None:
    """422 naming ``field`` when ``value`` holds a control character."""
    for position, char in enumerate(value):
        if unicodedata.category(char) in _CONTROL_CATEGORIES:
            raise ServiceError(422, f"must not contain control characters; U+{ord(char):04X} at position {position}",
                               field=field, code="control_character")
