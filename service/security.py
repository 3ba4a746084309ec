"""Optional API keys on every /v1 route (``STRIBECK_API_KEY``, ``STRIBECK_API_KEYS``), the
WebSocket ``/v1/stream`` included (the key goes on the upgrade request); health endpoints stay open.

A pure ASGI middleware, so the check costs one header scan and no per-route dependency. The key
may come as ``Authorization: Bearer <key>`` or ``X-API-Key: <key>``; it is compared in constant
time (``hmac.compare_digest``) with every configured key, and never logged or echoed. The position
of the key that matched goes into ``scope["state"][API_KEY_STATE]`` (the per-key rate limit of
:mod:`service.ratelimit` keys on it, and jobs belong to the key's identity, :func:`key_identity`).
"""

from __future__ import annotations

import hashlib
import hmac

from fastapi import Request, Security
from fastapi.security import APIKeyHeader, HTTPBearer
from starlette.types import ASGIApp, Receive, Scope, Send

from .problems import problem_body, send_problem

PROTECTED_PREFIX = "/v1"
#: ``scope["state"]`` entry: the position of the configured key a request carried.
API_KEY_STATE = "stribeck_api_key"

#: The two ways to send the key, as FastAPI security dependencies: the app puts them on the /v1
#: routers when a key is configured, so the OpenAPI document declares the key where it is needed.
#: They refuse nothing (``auto_error=False``): :class:`ApiKeyMiddleware` checks the key, before
#: routing, so that unknown /v1 paths and methods need it too and reveal nothing.
OPENAPI_SECURITY = [
    Security(HTTPBearer(auto_error=False, scheme_name="bearerAuth", description="The API key as a bearer token.")),
    Security(APIKeyHeader(name="X-API-Key", auto_error=False, scheme_name="apiKeyHeader", description="The API key.")),
]


#: scrypt's cost for a key's identity: computed once per key at start-up (~50 ms each), so a copy
#: of the job store does not give the keys away to a guessing attack.
_IDENTITY_COST = {"n": 2**14, "r": 8, "p": 1}


def key_identities(api_keys: tuple[bytes, ...]) -> tuple[str, ...]:
    """A one-way, stable identity of each key (in the order of the keys): what the job store keeps
    as a job's owner, never the key itself."""
    return tuple(hashlib.scrypt(key, salt=b"stribeck job owner", dklen=16, **_IDENTITY_COST).hex() for key in api_keys)


def key_identity(request: Request) -> str | None:
    """The identity of the API key the request carried; None when the server has no keys."""
    position = request.scope.get("state", {}).get(API_KEY_STATE)
    return None if position is None else request.app.state.api_key_identities[position]


def _matches(candidate: bytes | None, expected: bytes) -> bool:
    # compare_digest on equal-length inputs is constant time; a None still costs one comparison.
    return hmac.compare_digest(candidate if candidate is not None else b"", expected) and candidate is not None


class ApiKeyMiddleware:
    def __init__(self, app: ASGIApp, api_keys: tuple[bytes, ...]) -> None:
        self.app = app
        self.expected = api_keys

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket") or not scope["path"].startswith(PROTECTED_PREFIX):
            await self.app(scope, receive, send)
            return
        bearer = header_key = None
        for name, value in scope["headers"]:
            if name == b"authorization" and value[:7].lower() == b"bearer ":
                bearer = value[7:].strip()
            elif name == b"x-api-key":
                header_key = value.strip()
        # Both headers compared with every key, so timing does not tell which carried a near-miss.
        matched = None
        for position, expected in enumerate(self.expected):
            ok_bearer = _matches(bearer, expected)
            ok_header = _matches(header_key, expected)
            if (ok_bearer or ok_header) and matched is None:
                matched = position
        if matched is not None:
            scope.setdefault("state", {})[API_KEY_STATE] = matched
            await self.app(scope, receive, send)
            return
        message = "missing or wrong API key; send 'Authorization: Bearer <key>' or 'X-API-Key: <key>'"
        # A WebSocket upgrade is refused the same way: 401 with this body, no session.
        problem = problem_body(401, f"Authorization: {message}", scope["path"],
                               [{"field": "Authorization", "message": message, "type": "unauthorized"}])
        await send_problem(scope, receive, send, problem, {"WWW-Authenticate": "Bearer"})
