"""Every error as an RFC 9457 problem-details body naming the field and the problem.

Validation errors are 422 (400 for malformed JSON; 415 for a non-JSON body comes from
:mod:`service.body`); service limits raise
:class:`ServiceError` with their own status (401, 404, 413, 429, 503). Unexpected exceptions become
a bare 500 with no stack trace or internal path in the body.
"""

from __future__ import annotations

import logging
from http import HTTPStatus
from typing import Any

import orjson
from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.responses import Response
from starlette.websockets import WebSocket

from schemas.problems import PROBLEM_MEDIA_TYPE, Problem

log = logging.getLogger("stribeck.service")


class ServiceError(Exception):
    """A client-visible error with its HTTP status, the field at fault and extra headers."""

    def __init__(self, status: int, detail: str, field: str = "", code: str = "", headers: dict | None = None):
        super().__init__(detail)
        self.status = status
        self.detail = detail
        self.field = field
        self.code = code or HTTPStatus(status).phrase.lower().replace(" ", "_")
        self.headers = headers or {}


def field_name(loc: tuple | list) -> str:
    """('body', 'requests', 2, 'q', 3) -> 'requests[2].q[3]'."""
    parts = list(loc)
    if parts and parts[0] in ("body", "query", "path", "header"):
        parts = parts[1:]
    name = ""
    for part in parts:
        if isinstance(part, int):
            name += f"[{part}]"
        else:
            name += f".{part}" if name else str(part)
    return name


def _message(error: dict) -> str:
    msg = str(error.get("msg", "invalid"))
    return msg.removeprefix("Value error, ")


def problem_body(status: int, detail: str, instance: str | None, errors: list[dict] | None = None) -> dict:
    """The problem-details document (:class:`schemas.problems.Problem`) as a dict."""
    return {
        "type": "about:blank",
        "title": HTTPStatus(status).phrase,
        "status": status,
        "detail": detail,
        "instance": instance,
        "errors": errors or [],
    }


def problem_response(
    status: int, detail: str, instance: str | None, errors: list[dict] | None = None, headers: dict | None = None
) -> Response:
    return _send(problem_body(status, detail, instance, errors), headers)


def validation_problem(raw: list[dict], instance: str | None) -> dict:
    """The problem of a body that failed validation (pydantic's ``errors()``, located as the
    client wrote it): 400 for malformed JSON, else 422 naming every field."""
    if any(e.get("type") == "json_invalid" for e in raw):
        reason = next((e.get("ctx", {}).get("error", "") for e in raw if e.get("type") == "json_invalid"), "")
        detail = f"body: malformed JSON ({reason})" if reason else "body: malformed JSON"
        return problem_body(400, detail, instance, [{"field": "body", "message": detail, "type": "json_invalid"}])
    errors = [{"field": field_name(e.get("loc", ())), "message": _message(e), "type": str(e.get("type", ""))} for e in raw]
    detail = "; ".join(f"{e['field'] or 'body'}: {e['message']}" for e in errors[:10])
    if len(errors) > 10:
        detail += f"; ... ({len(errors)} errors)"
    return problem_body(422, detail, instance, errors)


def service_problem(exc: ServiceError, instance: str | None) -> dict:
    """The problem of a :class:`ServiceError`."""
    detail = f"{exc.field}: {exc.detail}" if exc.field else exc.detail
    return problem_body(exc.status, detail, instance, [{"field": exc.field, "message": exc.detail, "type": exc.code}])


def busy_problem(reason: str, detail: str, instance: str | None, retry_after: int,
                 close: bool = False) -> tuple[dict, dict]:
    """503 + ``Retry-After`` (+ ``Connection: close``): the server sheds this request or upgrade."""
    headers = {"Retry-After": str(retry_after)}
    if close:
        headers["Connection"] = "close"
    message = f"server busy: {detail}; retry later"
    return problem_body(503, message, instance, [{"field": "", "message": message, "type": f"too_many_{reason}"}]), headers


def _send(problem: dict, headers: dict | None = None) -> Response:
    return Response(orjson.dumps(problem), status_code=problem["status"], media_type=PROBLEM_MEDIA_TYPE,
                    headers=headers)


async def send_problem(scope, receive, send, problem: dict, headers: dict | None = None) -> None:
    """Answer an HTTP request with ``problem``, or refuse a WebSocket upgrade with it (the
    WebSocket Denial Response extension: the client gets the HTTP status and the body, no
    session), from a pure ASGI middleware or a route."""
    response = _send(problem, headers)
    if scope["type"] == "websocket":
        await WebSocket(scope, receive, send).send_denial_response(response)
    else:
        await response(scope, receive, send)


async def _validation_handler(request: Request, exc: RequestValidationError) -> Response:
    return _send(validation_problem(exc.errors(), request.url.path))


async def _http_handler(request: Request, exc: StarletteHTTPException) -> Response:
    detail = exc.detail if isinstance(exc.detail, str) else HTTPStatus(exc.status_code).phrase
    field = "body" if exc.status_code == 413 else ""
    kind = HTTPStatus(exc.status_code).phrase.lower().replace(" ", "_")
    errors = [{"field": field, "message": detail, "type": kind}]
    detail = f"{field}: {detail}" if field else detail
    return problem_response(exc.status_code, detail, request.url.path, errors, getattr(exc, "headers", None))


async def _service_handler(request: Request, exc: ServiceError) -> Response:
    return _send(service_problem(exc, request.url.path), exc.headers)


async def _unexpected_handler(request: Request, exc: Exception) -> Response:
    # The traceback goes to the server log only; the body names nothing internal.
    log.error("unhandled error on %s %s: %s", request.method, request.url.path, type(exc).__name__, exc_info=exc)
    return problem_response(500, "internal error; the request was not completed", request.url.path)


def install(app: FastAPI) -> None:
    app.add_exception_handler(RequestValidationError, _validation_handler)
    app.add_exception_handler(StarletteHTTPException, _http_handler)
    app.add_exception_handler(ServiceError, _service_handler)
    app.add_exception_handler(Exception, _unexpected_handler)


def problem_responses(*statuses: int) -> dict[int | str, dict[str, Any]]:
    """OpenAPI ``responses`` entries: these statuses answer with a problem-details body."""
    content = {PROBLEM_MEDIA_TYPE: {"schema": {"$ref": "#/components/schemas/Problem"}}}
    return {status: {"model": Problem, "description": HTTPStatus(status).phrase, "content": content} for status in statuses}
