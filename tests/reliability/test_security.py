"""Security over real HTTP, beyond tests/service/test_security.py (which drives the app in-process).

With ``STRIBECK_API_KEY`` set on a real uvicorn logging at debug level with the access log on:
every /v1 route (and unknown /v1 paths, which must not reveal what exists) answers 401 without
the key; the key is accepted only from the two documented headers (never a query parameter);
it appears in no log line, no response, no metric and not on the process command line; and the
comparison goes through ``hmac.compare_digest`` (constant time) for every candidate.
"""

import hmac

import httpx
import pytest

from service import security
from tests.reliability.server import LocalServer
from tests.service.conftest import make_client, resolve_body

KEY = "reliability-key-9f83b1c2d4"
CALLS = [
    ("GET", "/v1/robots", None),
    ("GET", "/v1/robots/paper_arm", None),
    ("POST", "/v1/resolve", resolve_body("qp")),
    ("POST", "/v1/resolve/batch", {"requests": [resolve_body()]}),
    ("POST", "/v1/kinematics", {"q": resolve_body()["q"]}),
    ("POST", "/v1/simulate?max_points=2", {"resolver": "pinv", "duration": 2.0}),
    ("POST", "/v1/compare", {"resolvers": [{"resolver": "pinv"}], "duration": 2.0}),
    ("GET", "/v1/does-not-exist", None),
    ("DELETE", "/v1/resolve", None),
]


@pytest.fixture(scope="module")
def keyed_server():
    env = {"STRIBECK_API_KEY": KEY, "STRIBECK_LOG_LEVEL": "debug", "STRIBECK_ACCESS_LOG": "true"}
    with LocalServer(env) as server:
        yield server


@pytest.mark.parametrize("method,path,body", CALLS, ids=[f"{c[0]} {c[1]}" for c in CALLS])
def test_every_v1_path_needs_the_key_over_http(keyed_server, method, path, body):
    with httpx.Client(base_url=keyed_server.url, timeout=60) as client:
        for headers, query in (({}, ""), ({"X-API-Key": KEY.upper()}, ""), ({"Authorization": f"Basic {KEY}"}, ""),
                               ({}, f"api_key={KEY}"), ({"Authorization": f"Bearer {KEY}0"}, ""),
                               ({"X-API-Key": KEY[:-1]}, "")):
            target = path + (("&" if "?" in path else "?") + query if query else "")
            response = client.request(method, target, json=body, headers=headers)
            assert response.status_code == 401, (headers, query, response.text)
            assert response.headers["www-authenticate"] == "Bearer"
            assert KEY not in response.text
        for headers in ({"Authorization": f"Bearer {KEY}"}, {"X-API-Key": KEY}):
            response = client.request(method, path, json=body, headers=headers)
            expected = {"/v1/does-not-exist": 404}.get(path, 405 if method == "DELETE" else 200)
            assert response.status_code == expected, response.text
            assert KEY not in response.text


def test_the_key_leaks_nowhere():
    # A server of its own: the test above sends the key in a query string on purpose (refused),
    # and the access log records URLs as sent; a client that puts the key in the URL leaks it.
    env = {"STRIBECK_API_KEY": KEY, "STRIBECK_LOG_LEVEL": "debug", "STRIBECK_ACCESS_LOG": "true"}
    with LocalServer(env) as keyed_server, httpx.Client(base_url=keyed_server.url, timeout=30) as client:
        client.post("/v1/resolve", json=resolve_body(), headers={"X-API-Key": KEY})
        client.post("/v1/resolve", json={"bad": 1}, headers={"Authorization": f"Bearer {KEY}"})
        client.post("/v1/resolve", json=resolve_body(), headers={"X-API-Key": KEY + "x"})
        exposed = [client.get(p).text for p in ("/metrics", "/openapi.json", "/readyz", "/healthz")]
        cmdline = open(f"/proc/{keyed_server.pid}/cmdline", "rb").read().decode(errors="replace")
        log = keyed_server.log()
    assert "POST /v1/resolve" in log  # the access log is on: the check below reads real log lines
    assert KEY not in log and KEY[:12] not in log
    assert all(KEY not in text for text in exposed)
    assert KEY not in cmdline  # the key is read from the environment, never a flag


def test_every_candidate_goes_through_compare_digest(monkeypatch):
    calls = []
    real = hmac.compare_digest

    def recording(a, b):
        calls.append((bytes(a), bytes(b)))
        return real(a, b)

    monkeypatch.setattr(security.hmac, "compare_digest", recording)
    with make_client(api_key=KEY) as client:
        assert client.post("/v1/resolve", json=resolve_body(), headers={"X-API-Key": "wrong"}).status_code == 401
        assert client.post("/v1/resolve", json=resolve_body(), headers={"X-API-Key": KEY}).status_code == 200
    assert (b"wrong", KEY.encode()) in calls and (KEY.encode(), KEY.encode()) in calls


def test_cors_stays_off_on_the_real_server(keyed_server):
    preflight = httpx.options(keyed_server.url + "/v1/resolve", headers={
        "Origin": "https://evil.example", "Access-Control-Request-Method": "POST"}, timeout=10)
    assert "access-control-allow-origin" not in preflight.headers
