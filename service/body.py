"""JSON request bodies parsed and validated in one pass by pydantic-core, straight from bytes.

FastAPI's own body handling decodes JSON with the stdlib and then validates the resulting dict, in
Python mode; ``model_validate_json`` does both in one pass, about twice as fast, and validates in
JSON mode. Routes take the ``Request``, call :func:`parse_body`, and declare their body for the
OpenAPI document with :func:`json_body`. Errors keep FastAPI's locations (``("body", "q", 3)``)
and go through the same problem-details handler.
"""

from __future__ import annotations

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
    return body.root if union else body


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
