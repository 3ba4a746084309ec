"""POST /v1/resolve and /v1/resolve/batch against the physics: the returned joint rates, with the
momentum-conserving base motion, must move the end effector with the commanded twist."""

import anyio
import numpy as np
import orjson
import pytest

from schemas.resolve import BatchResponse, ResolveRequest, ResolveResponse
from service.app import create_app
from service.settings import Settings
from solvers.resolvers.qp import DEFAULT_CHAIN
from tests.service.conftest import finite_everywhere, make_client, resolve_body
from tests.service.physics import (
    ee_twist_by_finite_difference,
    momentum_conserving_velocity,
    performance_index,
    total_momentum,
)

V_S = np.deg2rad(0.2)


def _check_task(paper_model, body: dict, dq: list[float]) -> None:
    base = body.get("base") or {}
    q_full = paper_model.configuration(body["q"], base.get("position"), base.get("orientation"))
    v = momentum_conserving_velocity(paper_model, q_full, np.asarray(dq))
    assert np.allclose(total_momentum(paper_model, q_full, v), 0.0, atol=1e-9)
    twist = ee_twist_by_finite_difference(paper_model, q_full, v)
    np.testing.assert_allclose(twist, body["twist"], atol=1e-7)


@pytest.mark.parametrize("resolver", ["pinv", "gpm", "qp"])
def test_resolve_tracks_the_twist_with_zero_momentum(client, paper_model, resolver):
    body = resolve_body(resolver)
    response = client.post("/v1/resolve", json=body)
    assert response.status_code == 200, response.text
    assert response.headers["content-type"] == "application/json"
    data = response.json()
    ResolveResponse.model_validate(data)
    assert finite_everywhere(data)
    assert data["resolver"] == resolver and data["status"] in ("ok", "degraded")
    assert len(data["dq"]) == 7
    _check_task(paper_model, body, data["dq"])
    abs_dq = np.abs(data["dq"])
    below = [i for i in range(7) if abs_dq[i] < V_S * (1 - 1e-6)]
    assert data["diagnostics"]["joints_below_stribeck"] == below
    assert data["diagnostics"]["min_abs_dq"] == pytest.approx(abs_dq.min())


def test_gpm_reports_the_papers_performance_index(client):
    body = resolve_body("gpm", gpm={"lambda": -1.0, "rho": 1e-4, "factor": "balanced"})
    data = client.post("/v1/resolve", json=body).json()
    details = data["diagnostics"]["gpm"]
    assert details["H"] == pytest.approx(performance_index(np.asarray(body["dq"]), V_S), rel=1e-9)
    assert details["factor"] == "balanced"
    # The paper's gate: lambda is zeroed exactly when gamma >= 0.
    assert (details["lambda"] == 0.0) == (details["gamma"] >= 0.0)


def test_qp_lifts_joints_to_the_stribeck_floor_where_it_has_no_slack(client, paper_model):
    body = resolve_body("qp", qp={"margin": 0.01})
    data = client.post("/v1/resolve", json=body).json()
    details = data["diagnostics"]["qp"]
    assert details["verified"] is True
    assert len(details["slack"]) == len(details["signs"]) == 7
    assert set(details["signs"]) <= {-1, 1}  # a side of the floor per joint, never 0
    abs_dq = np.abs(data["dq"])
    # Joints whose floor slack is zero sit on or above v_s (1 + margin), up to solver tolerance.
    for i, slack in enumerate(details["slack"]):
        if slack == 0.0:
            assert abs_dq[i] >= V_S * 1.01 * (1 - 1e-6)
    _check_task(paper_model, body, data["dq"])
    if any(s > 0 for s in details["slack"]):  # a relaxed floor must be reported
        assert data["status"] == "degraded" and data["diagnostics"]["notes"]


def test_rotated_base_still_tracks_the_inertial_twist(client, paper_model):
    half = np.deg2rad(35.0) / 2
    base = {"position": [1.0, -2.0, 0.5], "orientation": [0.0, np.sin(half), 0.0, np.cos(half)]}
    body = resolve_body("gpm", base=base)
    data = client.post("/v1/resolve", json=body).json()
    _check_task(paper_model, body, data["dq"])


def test_window_inactive_runs_plain_pinv(client):
    pinv = client.post("/v1/resolve", json=resolve_body("pinv")).json()
    outside = client.post("/v1/resolve", json=resolve_body("gpm", window_active=False)).json()
    assert outside["resolver"] == "pinv"
    np.testing.assert_allclose(outside["dq"], pinv["dq"], rtol=0, atol=1e-15)
    assert outside["diagnostics"]["gpm"] is None


def test_custom_stribeck_velocity_is_used_and_echoed(client):
    data = client.post("/v1/resolve", json=resolve_body("pinv", stribeck_velocity=0.5)).json()
    assert data["stribeck_velocity"] == 0.5
    assert data["diagnostics"]["joints_below_stribeck"] == list(range(7))  # every |dq| << 0.5 rad/s


def test_singular_configuration_is_degraded_not_an_error(client):
    # All joints at zero: the arm is stretched along a line, J* loses rank.
    body = resolve_body("gpm", q=[0.0] * 7)
    response = client.post("/v1/resolve", json=body)
    assert response.status_code == 200
    data = response.json()
    assert finite_everywhere(data)
    if data["diagnostics"]["sigma_min"] < 1e-2:
        assert data["status"] in ("degraded", "failed") and data["diagnostics"]["notes"]


def test_huge_twist_answers_finitely(client):
    body = resolve_body("qp", twist=[1e3, -1e3, 1e3, 1e3, -1e3, 1e3], q=[0.0] * 7)
    response = client.post("/v1/resolve", json=body)
    assert response.status_code == 200
    assert finite_everywhere(response.json())


def test_batch_answers_in_order_like_single_requests(client):
    bodies = [resolve_body(r, twist=[0.01 * (i + 1), 0, 0, 0, 0, 0]) for i, r in enumerate(["pinv", "gpm", "qp", "gpm"])]
    response = client.post("/v1/resolve/batch", json={"requests": bodies})
    assert response.status_code == 200, response.text
    results = BatchResponse.model_validate(response.json()).results
    assert [r.resolver for r in results] == ["pinv", "gpm", "qp", "gpm"]
    for body, result in zip(bodies, results):
        single = client.post("/v1/resolve", json=body).json()
        np.testing.assert_allclose(result.dq, single["dq"], rtol=1e-12, atol=1e-15)


def test_batch_error_names_the_item(client):
    bodies = [resolve_body("pinv"), resolve_body("pinv", q=[0.0] * 6)]
    response = client.post("/v1/resolve/batch", json={"requests": bodies})
    assert response.status_code == 422
    assert response.json()["errors"][0]["field"] == "requests[1].q"


def test_batch_length_is_bounded(client):
    response = client.post("/v1/resolve/batch", json={"requests": [resolve_body()] * 257})
    assert response.status_code == 422
    assert response.json()["errors"][0]["field"] == "requests"
    assert "256" in response.json()["detail"]


def test_qp_fallbacks_are_reported_and_counted(client):
    def fallbacks_total(text):
        return sum(float(l.rsplit(" ", 1)[1]) for l in text.splitlines() if l.startswith("stribeck_resolver_fallbacks_total{"))

    # A time limit no backend can meet (the server's, on its routes): every answer is rejected and
    # the chain ends at pinv.
    with make_client(resolve_qp_time_limit_seconds=1e-9) as strict:
        before = fallbacks_total(strict.get("/metrics").text)
        data = strict.post("/v1/resolve", json=resolve_body("qp")).json()
        after = fallbacks_total(strict.get("/metrics").text)
    ResolveResponse.model_validate(data)
    details = data["diagnostics"]["qp"]
    assert data["status"] == "degraded" and data["diagnostics"]["notes"]
    assert [f["backend"] for f in details["fallbacks"]] == list(DEFAULT_CHAIN)  # the default chain, in order
    assert all(f["reason"] for f in details["fallbacks"])
    assert after == before + len(DEFAULT_CHAIN)


def test_resolve_builds_no_model_opens_no_file_and_logs_nothing(client, monkeypatch, caplog):
    import builtins
    import logging

    import pinocchio as pin

    import solvers.model

    client.post("/v1/resolve", json=resolve_body("qp"))  # every resolver already built once

    def forbidden(*args, **kwargs):
        raise AssertionError("called on the resolve path")

    monkeypatch.setattr(solvers.model, "build_pinocchio_model", forbidden)
    monkeypatch.setattr(pin.Model, "createData", forbidden)
    monkeypatch.setattr(builtins, "open", forbidden)
    caplog.set_level(logging.INFO)
    for resolver in ("pinv", "gpm", "qp"):
        response = client.post("/v1/resolve", json=resolve_body(resolver))
        assert response.status_code == 200, response.text
    assert not [r for r in caplog.records if r.levelno >= logging.INFO and r.name != "httpx"]  # httpx: the test client


def test_resolve_gives_unbounded_qp_requests_the_server_time_limit(client, monkeypatch):
    from solvers import stepping

    seen = []
    real = stepping.CommandStepper.__init__

    def spy(self, resolver, *args, **kwargs):  # the resolver every step of the request runs
        seen.append(resolver.parameters)
        real(self, resolver, *args, **kwargs)

    monkeypatch.setattr(stepping.CommandStepper, "__init__", spy)
    client.post("/v1/resolve", json=resolve_body("qp"))
    client.post("/v1/resolve", json=resolve_body("qp", qp={"margin": 0.2}))
    assert [p.time_limit_s for p in seen] == [0.02, 0.02]
    refused = client.post("/v1/resolve", json=resolve_body("qp", qp={"time_limit_s": 0.5}))
    assert refused.status_code == 422  # the server's limit, not a request's: not on the wire


def test_a_request_without_parameters_reuses_its_resolver_without_building_parameters(monkeypatch):
    # The hot path: a request without a parameter block must not build QpParams and QpParameters
    # only to form the cache key. Once built, the default resolver is a plain lookup.
    from service import resolvers

    request = ResolveRequest.model_validate(resolve_body("qp")).root
    first = resolvers.resolver_for(request, time_limit=0.02)

    def forbidden(*args, **kwargs):
        raise AssertionError("parameters built for a request without a parameter block")

    monkeypatch.setattr(resolvers, "parameters_of", forbidden)
    assert resolvers.resolver_for(request, time_limit=0.02) is first
    assert first.parameters.time_limit_s == 0.02
    gpm = ResolveRequest.model_validate(resolve_body("gpm")).root
    assert resolvers.resolver_for(gpm, time_limit=0.02) is resolvers.resolver_for(gpm)


def test_batch_past_its_deadline_answers_503_instead_of_finishing():
    # The batch job checks should_stop between requests, so the job deadline stops it.
    with make_client(job_timeout_seconds=1e-9) as timed_out:
        response = timed_out.post("/v1/resolve/batch", json={"requests": [resolve_body("qp")] * 64})
    assert response.status_code == 503, response.text
    assert response.json()["detail"].startswith("the run exceeded")
    assert response.headers["retry-after"]


def test_batch_stops_when_its_client_disconnects():
    # A raw ASGI call whose client is gone right after sending the body: the pool's disconnect
    # watcher (only running when the route hands it the request) must stop the batch early.
    app = create_app(Settings())
    resolved = []
    record = app.state.metrics.record_resolution
    app.state.metrics.record_resolution = lambda *args: (resolved.append(args), record(*args))
    body = orjson.dumps({"requests": [resolve_body("qp")] * 256})
    messages = [{"type": "http.request", "body": body, "more_body": False}]
    sent = []

    async def receive():
        if messages:
            return messages.pop(0)
        return {"type": "http.disconnect"}

    async def send(message):
        sent.append(message)

    scope = {
        "type": "http", "asgi": {"version": "3.0"}, "http_version": "1.1", "method": "POST", "scheme": "http",
        "path": "/v1/resolve/batch", "raw_path": b"/v1/resolve/batch", "query_string": b"", "root_path": "",
        "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())],
        "client": ("127.0.0.1", 1), "server": ("127.0.0.1", 80),
    }
    anyio.run(app, scope, receive, send)
    start = next(m for m in sent if m["type"] == "http.response.start")
    assert start["status"] == 503
    assert b"client disconnected" in b"".join(m.get("body", b"") for m in sent if m["type"] == "http.response.body")
    assert len(resolved) < 256
