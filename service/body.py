"""JSON request bodies parsed and validated in one pass by pydantic-core, straight from bytes.

FastAPI's own body handling decodes JSON with the stdlib and validates the resulting dict: about
half the cost of a resolve. Routes here take the raw request, call :func:`parse_body`, and declare
the schema for OpenAPI with :func:`json_body`, so the document is unchanged. Errors keep FastAPI's
locations (``("body", "q", 3)``) and go through the same problem-details handler.
"""

from __future__ import annotations

from typing import Any, TypeVar

from fastapi import Request
from fastapi.exceptions import RequestValidationError
from pydantic import BaseModel, RootModel, ValidationError

from schemas.resolvers import client_errors

from .problems import ServiceError

Model = TypeVar("Model", bound=BaseModel)

#: Models referenced by ``json_body``; :func:`service.app.create_app` puts their schemas in
#: ``components.schemas`` of the OpenAPI document.
BODY_MODELS: dict[str, type[BaseModel]] = {}


def json_body(model: type[BaseModel], description: str | None = None) -> dict[str, Any]:
    """``openapi_extra`` declaring a required JSON body of ``model``."""
    BODY_MODELS[model.__name__] = model
    body: dict[str, Any] = {
        "required": True,
        "content": {"application/json": {"schema": {"$ref": f"#/components/schemas/{model.__name__}"}}},
    }
    if description:
        body["description"] = description
    return {"requestBody": body}


def _is_json(content_type: str) -> bool:
    media = content_type.split(";", 1)[0].strip().lower()
    return media == "application/json" or (media.startswith("application/") and media.endswith("+json"))


async def _read(request: Request) -> bytes:
    """The whole body, straight from ``receive`` (Request.body() goes through an async generator)."""
    chunks = []
    while True:
        message = await request.receive()
        if message["type"] == "http.disconnect":
            raise ServiceError(400, "client disconnected before the body was complete", field="body", code="disconnected")
        chunks.append(message.get("body", b""))
        if not message.get("more_body", False):
            return chunks[0] if len(chunks) == 1 else b"".join(chunks)


async def parse_body(request: Request, model: type[Model]) -> Model:
    """The validated body. A :class:`~pydantic.RootModel` body (a discriminated union on
    ``resolver``) is returned as the variant it holds; errors are located as the client wrote the
    body (:func:`schemas.resolvers.client_errors`)."""
    # A scan of the raw header list: cheaper than building request.headers on this hot path.
    content_type = next((v.decode("latin-1") for k, v in request.scope["headers"] if k == b"content-type"), None)
    if content_type is not None and not _is_json(content_type):
        raise ServiceError(415, "content type must be application/json", field="body", code="content_type")
    raw = await _read(request)
    union = issubclass(model, RootModel)
    try:
        body = model.model_validate_json(raw)
    except ValidationError as exc:
        errors = client_errors(exc.errors(include_url=False, include_input=False), root_is_choice=union)
        for error in errors:
            error["loc"] = ("body", *error["loc"])
        raise RequestValidationError(errors) from None
    return body.root if union else body
