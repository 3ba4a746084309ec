"""Fast JSON responses: orjson straight from plain dicts, no second validation pass."""

from __future__ import annotations

import orjson
from starlette.responses import Response

_dumps = orjson.dumps
_CONTENT_TYPE = (b"content-type", b"application/json")


class JsonBytesResponse(Response):
    """A ``Response`` of ready JSON bytes whose headers are built directly: the same raw headers
    (content-length, then content-type) that ``Response.__init__`` would build, without its
    render / header-merging steps."""

    media_type = "application/json"

    def __init__(self, body: bytes, status_code: int = 200) -> None:
        self.status_code = status_code
        self.background = None
        self.body = body
        self.raw_headers = [(b"content-length", str(len(body)).encode()), _CONTENT_TYPE]


def json_response(payload, status_code: int = 200, headers: dict | None = None) -> Response:
    # Payloads are built from finite floats only (see service.translate), so orjson never meets NaN.
    if headers is None and 200 <= status_code and status_code not in (204, 304):
        return JsonBytesResponse(_dumps(payload), status_code)
    return Response(_dumps(payload), status_code=status_code, media_type="application/json", headers=headers)
