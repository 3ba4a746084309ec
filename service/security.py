"""Optional API key on every /v1 route (``STRIBECK_API_KEY``); health endpoints stay open.

The key may come as ``Authorization: Bearer <key>`` or ``X-API-Key: <key>``. It is compared in
constant time (``hmac.compare_digest``) and never logged or echoed.
"""

from __future__ import annotations

import hmac

from fastapi import Depends, Request
from fastapi.security import APIKeyHeader, HTTPAuthorizationCredentials, HTTPBearer

from .problems import ServiceError

_bearer = HTTPBearer(auto_error=False, description="API key as a bearer token (when the server has one).")
_header = APIKeyHeader(name="X-API-Key", auto_error=False, description="API key (when the server has one).")


def _matches(candidate: str | None, expected: bytes) -> bool:
    if not candidate:
        return False
    return hmac.compare_digest(candidate.encode("utf-8", "surrogateescape"), expected)


async def require_api_key(
    request: Request,
    bearer: HTTPAuthorizationCredentials | None = Depends(_bearer),
    header_key: str | None = Depends(_header),
) -> None:
    expected: bytes | None = request.app.state.api_key
    if expected is None:
        return
    # Check both so the time taken does not reveal which header carried a near-miss.
    ok_bearer = _matches(bearer.credentials if bearer else None, expected)
    ok_header = _matches(header_key, expected)
    if not (ok_bearer or ok_header):
        raise ServiceError(
            401,
            "missing or wrong API key; send 'Authorization: Bearer <key>' or 'X-API-Key: <key>'",
            field="Authorization",
            code="unauthorized",
            headers={"WWW-Authenticate": "Bearer"},
        )
