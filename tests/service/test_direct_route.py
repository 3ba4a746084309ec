"""POST /v1/resolve goes straight to its endpoint (service.fastpath); the answers must be the ones
FastAPI's router gives for the same request: status, headers and body, errors included."""

import json

import pytest

from service.fastpath import DirectRouteMiddleware
from tests.service.conftest import make_client, resolve_body


def _raw(body: dict) -> bytes:
    return json.dumps(body).encode()


CASES = [
    ("pinv", _raw(resolve_body("pinv")), "application/json"),
    ("gpm", _raw(resolve_body("gpm")), "application/json"),
    ("qp", _raw(resolve_body("qp")), "application/json"),
    ("gpm with a block and a base", _raw(resolve_body("gpm", gpm={"lambda": -2.0},
                                                      base={"orientation": [0, 0, 0.6, 0.8]})), "application/json"),
    ("q too short", _raw(resolve_body(q=[0.1] * 6)), "application/json"),
    ("block for another resolver", _raw(resolve_body("pinv", gpm={"rho": 1.0})), "application/json"),
    ("malformed JSON", b'{"resolver": "pinv", "q": [', "application/json"),
    ("empty body", b"", "application/json"),
    ("wrong content type", _raw(resolve_body()), "text/plain"),
    ("body over the limit", b" " * 5000 + _raw(resolve_body()), "application/json"),
]


def _comparable(response) -> tuple:
    body = response.json()
    if "diagnostics" in body:
        body["diagnostics"].pop("solve_time_us")  # wall time: differs between any two calls
        headers = [(k, v) for k, v in response.headers.items() if k != "content-length"]
    else:
        headers = list(response.headers.items())
    return response.status_code, headers, body


async def _through_fastapi(self, scope, receive, send):
    await self.app(scope, receive, send)


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_direct_answer_equals_the_routed_one(case, monkeypatch):
    _, raw, content_type = case
    headers = {"content-type": content_type}
    with make_client(max_body_bytes=4096) as client:
        direct = client.post("/v1/resolve", content=raw, headers=headers)
        with monkeypatch.context() as patch:
            patch.setattr(DirectRouteMiddleware, "__call__", _through_fastapi)
            routed = client.post("/v1/resolve", content=raw, headers=headers)
    assert _comparable(direct) == _comparable(routed)


def test_direct_route_is_counted_under_its_template_and_needs_the_key():
    with make_client(api_key="s3cret") as client:
        assert client.post("/v1/resolve", json=resolve_body()).status_code == 401
        assert client.post("/v1/resolve", json=resolve_body(), headers={"X-API-Key": "s3cret"}).status_code == 200
        text = client.get("/metrics").text
    # The key is checked before any route is matched: a refusal is "unmatched", as it always was.
    assert 'stribeck_http_requests_total{endpoint="unmatched",method="POST",status="401"} 1.0' in text
    assert 'stribeck_http_requests_total{endpoint="/v1/resolve",method="POST",status="200"} 1.0' in text
    assert 'stribeck_resolutions_total{resolver="pinv",status="ok"} 1.0' in text


def test_other_methods_and_paths_still_go_through_the_router(client):
    assert client.get("/v1/resolve").status_code == 405
    assert client.post("/v1/resolve/", json=resolve_body()).status_code in (200, 307, 404)
    assert client.post("/v1/resolve/batch", json={"requests": [resolve_body()]}).status_code == 200


def test_healthz_is_dispatched_directly_with_the_routed_answer(monkeypatch):
    """GET /healthz, the benchmark's trivial endpoint, takes the same direct path as resolve (so
    their throughput ratio compares like with like) and answers exactly as FastAPI's route does."""
    calls = []
    inner = DirectRouteMiddleware.__call__

    async def spy(self, scope, receive, send):
        if scope["type"] == "http":
            calls.append(self.routes.get((scope["method"], scope["path"])) is not None)
        await inner(self, scope, receive, send)

    monkeypatch.setattr(DirectRouteMiddleware, "__call__", spy)
    with make_client() as client:
        direct = client.get("/healthz")
        with monkeypatch.context() as patch:
            patch.setattr(DirectRouteMiddleware, "__call__", _through_fastapi)
            routed = client.get("/healthz")
        assert client.post("/healthz").status_code == 405  # other methods: FastAPI's answer
        text = client.get("/metrics").text
    assert calls[0] is True
    assert (direct.status_code, list(direct.headers.items()), direct.json()) == (
        routed.status_code, list(routed.headers.items()), routed.json())
    assert 'stribeck_http_requests_total{endpoint="/healthz",method="GET",status="200"} 2.0' in text
