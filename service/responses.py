"""JSON answers: orjson bytes in an ordinary Starlette ``Response``.

The routes build plain dicts of finite floats (:mod:`service.translate`), so orjson writes them
directly; returning a ``Response`` tells FastAPI not to validate or serialise them a second time
(its documented "return a Response directly"). The OpenAPI document still shows each route's
``response_model``.
"""

from __future__ import annotations

import orjson
from starlette.responses import Response


def json_response(payload, status_code: int = 200, headers: dict | None = None) -> Response:
    # Payloads are built from finite floats only (see service.translate), so orjson never meets NaN.
    return Response(orjson.dumps(payload), status_code=status_code, media_type="application/json", headers=headers)
