"""Fast JSON responses: orjson straight from plain dicts, no second validation pass."""

from __future__ import annotations

import orjson
from starlette.responses import Response


def json_response(payload, status_code: int = 200, headers: dict | None = None) -> Response:
    # Payloads are built from finite floats only (see service.translate), so orjson never meets NaN.
    return Response(orjson.dumps(payload), status_code=status_code, media_type="application/json", headers=headers)
