"""Bad input catalogue: each case gets the right 4xx, an RFC 9457 body naming the field, and the
server keeps answering correctly afterwards."""

import json

import pytest

from tests.service.conftest import finite_everywhere, resolve_body

Q7 = [0.1] * 7


def _raw(body: dict) -> bytes:
    return json.dumps(body).encode()


def _with(**changes):
    body = resolve_body("gpm")
    body.update(changes)
    return _raw(body)


def _sim(**fields):
    return _raw({"resolver": "pinv", **fields})


CASES = [
    # (id, path, raw body, content type, status, field, words in the message)
    ("q too short", "/v1/resolve", _with(q=[0.1] * 6), None, 422, "q", "7 entries"),
    ("dq too long", "/v1/resolve", _with(dq=[0.1] * 8), None, 422, "dq", "7 entries"),
    ("twist length", "/v1/resolve", _with(twist=[0.0] * 5), None, 422, "twist", "at least 6"),
    ("NaN in q", "/v1/resolve", _with(q=[float("nan")] + [0.1] * 6), None, 422, "q[0]", "finite"),
    ("Infinity in twist", "/v1/resolve", _with(twist=[0, 0, float("inf"), 0, 0, 0]), None, 422, "twist[2]", "finite"),
    ("string in dq", "/v1/resolve", _with(dq=["fast"] + [0.1] * 6), None, 422, "dq[0]", "number"),
    ("null in q", "/v1/resolve", _with(q=[None] + [0.1] * 6), None, 422, "q[0]", "number"),
    ("q is not a list", "/v1/resolve", _with(q="0,0,0"), None, 422, "q", "valid array"),
    ("huge number 1e308", "/v1/resolve", _with(twist=[1e308, 0, 0, 0, 0, 0]), None, 422, "twist[0]", "less than or equal"),
    ("non-unit quaternion", "/v1/resolve", _with(base={"orientation": [0, 0, 0.5, 0.5]}), None, 422,
     "base.orientation", "unit quaternion"),
    ("zero quaternion", "/v1/resolve", _with(base={"orientation": [0, 0, 0, 0]}), None, 422, "base.orientation", "unit"),
    ("quaternion length", "/v1/resolve", _with(base={"orientation": [0, 0, 1]}), None, 422, "base.orientation", "at least 4"),
    ("negative v_s", "/v1/resolve", _with(stribeck_velocity=-0.1), None, 422, "stribeck_velocity", "greater than 0"),
    ("zero v_s", "/v1/resolve", _with(stribeck_velocity=0.0), None, 422, "stribeck_velocity", "greater than 0"),
    ("unknown resolver", "/v1/resolve", _with(resolver="magic"), None, 422, "resolver", "'pinv'"),
    ("unknown backend", "/v1/resolve", _raw(resolve_body("qp", qp={"backend": "cplex"})), None, 422, "qp.backend", "osqp"),
    ("unknown robot", "/v1/resolve", _with(robot="hal9000"), None, 422, "robot", "unknown robot"),
    ("block for another resolver", "/v1/resolve", _with(qp={"margin": 0.1}), None, 422, "qp", "resolver is 'gpm'"),
    ("preview horizon shorter than its step", "/v1/resolve",
     _raw(resolve_body("qp", qp={"sign_policy": "preview", "preview": {"horizon": 0.05}})), None, 422,
     "qp.preview.horizon", "step"),
    ("rho not positive", "/v1/resolve", _with(gpm={"rho": 0}), None, 422, "gpm.rho", "greater than 0"),
    ("unknown field (typo)", "/v1/resolve", _with(stribeck_velocty=0.1), None, 422, "stribeck_velocty", "not permitted"),
    ("missing twist", "/v1/resolve", _raw({"resolver": "pinv", "q": Q7, "dq": Q7}), None, 422, "twist", "required"),
    ("malformed JSON", "/v1/resolve", b'{"resolver": "pinv", "q": [', None, 400, "body", "malformed JSON"),
    ("empty body", "/v1/resolve", b"", None, 400, "body", "malformed JSON"),
    ("deeply nested JSON", "/v1/resolve", b"[" * 100_000 + b"]" * 100_000, None, 400, "body", "recursion"),
    ("wrong content type", "/v1/resolve", _with(), "text/plain", 415, "body", "application/json"),
    ("body over the limit", "/v1/resolve", b" " * (1 << 20) + _with(), None, 413, "body", "limit"),
    ("oversized batch", "/v1/resolve/batch", _raw({"requests": [resolve_body()] * 257}), None, 422, "requests", "256"),
    ("empty batch", "/v1/resolve/batch", _raw({"requests": []}), None, 422, "requests", "at least 1"),
    ("kinematics q length", "/v1/kinematics", _raw({"q": [0.0] * 3}), None, 422, "q", "7 entries"),
    ("control period not dividing", "/v1/simulate", _sim(control_period=0.03), None, 422, "control_period", "divide"),
    ("absurd control period", "/v1/simulate", _sim(control_period=1e-9), None, 422, "control_period", "greater than or equal"),
    ("absurd duration", "/v1/simulate", _sim(duration=1e9), None, 422, "duration", "less than or equal"),
    ("run too large", "/v1/simulate", _sim(duration=3000.0, control_period=0.001), None, 422, "control_period", "limit"),
    ("window outside duration", "/v1/simulate", _sim(window=[3.0, 50.0]), None, 422, "window", "t2 <= duration"),
    ("stiction below coulomb", "/v1/simulate", _sim(friction={"coulomb": 2.0, "stiction": 1.0}), None, 422,
     "friction.stiction", "coulomb"),
    ("unknown friction mode", "/v1/simulate", _sim(friction={"mode": "sticky"}), None, 422, "friction.mode", "'lugre'"),
    ("unstable CLIK gain", "/v1/simulate", _sim(clik_gain=50.0), None, 422, "clik_gain", "stable"),
    ("negative seed", "/v1/simulate", _sim(seed=-1), None, 422, "seed", "greater than or equal"),
    ("q0 length", "/v1/simulate", _sim(q0=[0.0] * 3), None, 422, "q0", "7 entries"),
    ("compare with no resolvers", "/v1/compare", _raw({"resolvers": []}), None, 422, "resolvers", "at least 1"),
    ("compare item backend", "/v1/compare", _raw({"resolvers": [{"resolver": "qp", "qp": {"backend": "x"}}]}), None, 422,
     "resolvers[0].qp.backend", "nullspace"),
]


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_bad_input_is_a_named_4xx(client, case):
    _, path, raw, content_type, status, field, words = case
    response = client.post(path, content=raw, headers={"content-type": content_type or "application/json"})
    assert response.status_code == status, response.text
    assert response.headers["content-type"] == "application/problem+json"
    problem = response.json()
    assert problem["status"] == status and problem["title"] and problem["instance"] == path
    assert field in [e["field"] for e in problem["errors"]], problem
    assert words.lower() in problem["detail"].lower(), problem["detail"]
    assert "Traceback" not in response.text and "/work/" not in response.text and ".py" not in response.text
    assert finite_everywhere(problem)
    # And the server still answers correctly.
    ok = client.post("/v1/resolve", json=resolve_body("pinv"))
    assert ok.status_code == 200 and ok.json()["status"] == "ok"


def test_catalogue_is_large_enough():
    assert len({c[0] for c in CASES}) >= 25


def test_wrong_method_and_unknown_route_are_problems(client):
    for response, status in ((client.get("/v1/resolve"), 405), (client.post("/v1/nothing", json={}), 404)):
        assert response.status_code == status
        assert response.headers["content-type"] == "application/problem+json"


def test_unexpected_exceptions_are_bare_500s(monkeypatch):
    from service.routers import resolve as resolve_router
    from tests.service.conftest import make_client

    def explode(*args, **kwargs):
        raise RuntimeError("secret internal detail at /srv/app/x.py")

    monkeypatch.setattr(resolve_router, "run_resolve", explode)
    with make_client() as client:
        response = client.post("/v1/resolve", json=resolve_body())
    assert response.status_code == 500
    assert response.headers["content-type"] == "application/problem+json"
    assert "secret" not in response.text and "x.py" not in response.text
