"""The API key switch, CORS switch and what error bodies may reveal."""

import logging

import pytest

from service.security import _matches
from tests.service.conftest import make_client, resolve_body
from tests.service.test_plans import PLAN_ROUTES
from tests.service.test_queued_jobs import JOB_ROUTES
from tests.service.test_sweeps import SWEEP_ROUTES

KEY = "s3cret-key-for-tests"
V1_CALLS = [
    ("GET", "/v1/robots", None),
    ("GET", "/v1/robots/paper_arm", None),
    ("POST", "/v1/resolve", resolve_body()),
    ("POST", "/v1/resolve/batch", {"requests": [resolve_body()]}),
    ("POST", "/v1/kinematics", {"q": resolve_body()["q"]}),
    ("POST", "/v1/simulate?format=json&max_points=3", {"resolver": "pinv", "duration": 1.0}),
    ("POST", "/v1/compare", {"resolvers": [{"resolver": "pinv"}], "duration": 1.0}),
    ("POST", "/v1/plan", {"duration": 1.0, "search": {"beam_width": 2, "passes": 1}}),
]


@pytest.fixture(scope="module")
def keyed():
    with make_client(api_key=KEY) as client:
        yield client


def test_every_v1_route_is_covered_here(keyed):
    paths = {p for p in keyed.get("/openapi.json").json()["paths"] if p.startswith("/v1")}
    covered = {path.split("?")[0] for _, path, _ in V1_CALLS} | {"/v1/robots/{name}"} | set(SWEEP_ROUTES) | set(JOB_ROUTES) \
        | set(PLAN_ROUTES)
    assert paths <= covered


@pytest.mark.parametrize("method,path,body", V1_CALLS, ids=[c[1] for c in V1_CALLS])
def test_key_required_on_every_v1_route(keyed, method, path, body, caplog):
    caplog.set_level(logging.DEBUG)
    for headers in ({}, {"Authorization": "Bearer wrong"}, {"X-API-Key": KEY[:-1]}, {"Authorization": KEY}):
        response = keyed.request(method, path, json=body, headers=headers)
        assert response.status_code == 401, (headers, response.text)
        assert response.headers["content-type"] == "application/problem+json"
        assert response.headers["www-authenticate"] == "Bearer"
        assert response.json()["errors"][0]["field"] == "Authorization"
    for headers in ({"Authorization": f"Bearer {KEY}"}, {"X-API-Key": KEY}, {"authorization": f"bearer {KEY}"}):
        response = keyed.request(method, path, json=body, headers=headers)
        assert response.status_code == 200, (headers, response.text)
        assert KEY not in response.text
    assert KEY not in caplog.text


def test_health_stays_open_with_a_key(keyed):
    for path in ("/healthz", "/readyz", "/metrics", "/openapi.json"):
        assert keyed.get(path).status_code == 200


def test_openapi_declares_the_key_only_when_configured(keyed, client):
    keyed_doc = keyed.get("/openapi.json").json()
    assert set(keyed_doc["components"]["securitySchemes"]) == {"bearerAuth", "apiKeyHeader"}
    assert keyed_doc["paths"]["/v1/resolve"]["post"]["security"]
    assert "security" not in keyed_doc["paths"]["/healthz"]["get"]
    open_doc = client.get("/openapi.json").json()
    assert "security" not in open_doc["paths"]["/v1/resolve"]["post"]


def test_no_key_configured_means_open(client):
    assert client.post("/v1/resolve", json=resolve_body()).status_code == 200


def test_comparison_is_exact():
    assert _matches(b"abc", b"abc")
    assert not _matches(b"abd", b"abc") and not _matches(b"", b"abc") and not _matches(None, b"abc")


def test_cors_is_off_by_default(client):
    response = client.options("/v1/resolve", headers={"Origin": "https://evil.example", "Access-Control-Request-Method": "POST"})
    assert "access-control-allow-origin" not in response.headers
    response = client.post("/v1/resolve", json=resolve_body(), headers={"Origin": "https://evil.example"})
    assert "access-control-allow-origin" not in response.headers


def test_cors_allows_only_configured_origins():
    with make_client(cors_origins="https://ground.example") as client:
        allowed = client.options("/v1/resolve", headers={"Origin": "https://ground.example",
                                                          "Access-Control-Request-Method": "POST"})
        assert allowed.headers["access-control-allow-origin"] == "https://ground.example"
        other = client.post("/v1/resolve", json=resolve_body(), headers={"Origin": "https://evil.example"})
        assert "access-control-allow-origin" not in other.headers


def test_cors_preflight_is_answered_before_the_key_check():
    with make_client(api_key=KEY, cors_origins="https://ground.example") as client:
        response = client.options("/v1/resolve", headers={"Origin": "https://ground.example",
                                                           "Access-Control-Request-Method": "POST"})
        assert response.status_code == 200
