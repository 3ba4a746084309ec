"""Bad-input catalogue over real HTTP (uvicorn on 127.0.0.1): each hostile or broken request gets
the right 4xx with an RFC 9457 body naming the field, and the server still resolves correctly.

tests/service/test_errors.py covers the common cases in-process; this table adds what only shows
on the wire or was found while fuzzing: values a lax parser would coerce ("0.1", true, "yes"),
number literals that overflow a double (1e309), NaN tokens, non-object bodies, invalid UTF-8,
chunked bodies over the limit, query parameters, every parameter block, and friction constants
whose ratio under- or overflows (eq. 6's g = T_c / sigma0; found by the fuzzer: NaN torques), and
Stribeck velocities so small that the QP's scaled data overflow (found by the fuzzer: 0.1-0.8 s
per resolve, every backend failing).
"""

import json

import httpx
import numpy as np
import pytest

from tests.service.conftest import finite_everywhere, resolve_body

Q7 = [0.1] * 7


def _resolve(resolver="gpm", **changes) -> bytes:
    return json.dumps(resolve_body(resolver, **changes)).encode()


def _splice(body: dict, key: str, literal: str) -> bytes:
    """``body`` as JSON with ``key``'s value replaced by a raw literal (NaN, 1e309, ...)."""
    marker = "__literal__"
    return json.dumps({**body, key: marker}).replace(f'"{marker}"', literal).encode()


def _sim(**fields) -> bytes:
    return json.dumps({"resolver": "pinv", **fields}).encode()


def _nested_objects(depth: int) -> bytes:
    return b'{"a":' * depth + b"1" + b"}" * depth


def _chunks(total: int, size: int = 16 * 1024):
    for _ in range(total // size):
        yield b" " * size


# (id, method, path, body, content type, status, field, words in detail)
CASES = [
    ("numeric string in q", "POST", "/v1/resolve", _resolve(q=["0.1"] + Q7[1:]), None, 422, "q[0]", "valid number"),
    ("boolean in dq", "POST", "/v1/resolve", _resolve(dq=Q7[:6] + [True]), None, 422, "dq[6]", "valid number"),
    ("string boolean", "POST", "/v1/resolve", _resolve(window_active="yes"), None, 422, "window_active", "valid boolean"),
    ("number as resolver", "POST", "/v1/resolve", _resolve(resolver=7), None, 422, "resolver", "'pinv'"),
    ("1e309 literal overflows", "POST", "/v1/resolve",
     _splice(resolve_body("pinv"), "twist", "[1e309, 0, 0, 0, 0, 0]"), None, 422, "twist[0]", "finite"),
    ("-1e400 literal in q", "POST", "/v1/resolve",
     _splice(resolve_body("pinv"), "q", "[-1e400, 0, 0, 0, 0, 0, 0]"), None, 422, "q[0]", "finite"),
    ("400-digit integer", "POST", "/v1/resolve",
     _splice(resolve_body("pinv"), "q", "[" + "9" * 400 + ", 0, 0, 0, 0, 0, 0]"), None, 422, "q[0]", "finite"),
    ("NaN token", "POST", "/v1/resolve", _splice(resolve_body("pinv"), "dq", "[NaN, 0, 0, 0, 0, 0, 0]"), None,
     422, "dq[0]", "finite"),
    ("NaN in gpm lambda", "POST", "/v1/resolve", _splice(resolve_body("gpm"), "gpm", '{"lambda": NaN}'), None,
     422, "gpm.lambda", "finite"),
    ("top-level array", "POST", "/v1/resolve", b"[1, 2, 3]", None, 422, "", "object"),
    ("JSON null body", "POST", "/v1/kinematics", b"null", None, 422, "", "object"),
    ("invalid UTF-8", "POST", "/v1/resolve", b'{"resolver": "pinv\xff\xfe"}', None, 400, "body", "malformed JSON"),
    ("trailing garbage", "POST", "/v1/resolve", _resolve() + b" }{", None, 400, "body", "malformed JSON"),
    ("deeply nested objects", "POST", "/v1/kinematics", _nested_objects(50_000), None, 400, "body", "malformed JSON"),
    ("multipart content type", "POST", "/v1/resolve", _resolve(), "multipart/form-data; boundary=x", 415, "body",
     "application/json"),
    ("v_s 1e-30 (QP overflow)", "POST", "/v1/resolve", _resolve("qp", stribeck_velocity=1e-30), None, 422,
     "stribeck_velocity", ">= 1e-06"),
    ("v_s 5e-324 in simulate", "POST", "/v1/simulate", _sim(resolver="qp", stribeck_velocity=5e-324), None, 422,
     "stribeck_velocity", ">= 1e-06"),
    ("qp weight 1e12 (ill-conditioned)", "POST", "/v1/resolve",
     _resolve("qp", qp={"advanced": {"task_slack_weight": 1e12}}), None, 422, "qp.advanced.task_slack_weight",
     "less than or equal"),
    ("qp speed cap (use limits.velocity)", "POST", "/v1/resolve", _resolve("qp", qp={"dq_max": 1.0}), None, 422,
     "qp.dq_max", "not permitted"),
    ("qp time limit (the server's)", "POST", "/v1/resolve", _resolve("qp", qp={"time_limit_s": 0.5}), None, 422,
     "qp.time_limit_s", "not permitted"),
    ("qp unknown fallback", "POST", "/v1/resolve", _resolve("qp", qp={"fallbacks": ["gurobi"]}), None, 422,
     "qp.fallbacks[0]", "nullspace"),
    ("qp unknown sign policy", "POST", "/v1/resolve", _resolve("qp", qp={"sign_policy": "random"}), None, 422,
     "qp.sign_policy", "keep"),
    ("gpm unknown factor", "POST", "/v1/resolve", _resolve(gpm={"factor": "liu"}), None, 422, "gpm.factor", "balanced"),
    ("gpm pole guard 1", "POST", "/v1/resolve", _resolve(gpm={"pole_guard": 1.0}), None, 422, "gpm.pole_guard", "less than 1"),
    ("base position length", "POST", "/v1/resolve", _resolve(base={"position": [0.0, 0.0]}), None, 422,
     "base.position", "at least 3"),
    ("base position absurd", "POST", "/v1/resolve", _resolve(base={"position": [1e7, 0.0, 0.0]}), None, 422,
     "base.position[0]", "less than or equal"),
    ("string in quaternion", "POST", "/v1/kinematics", json.dumps({"q": Q7, "base": {"orientation": [0, 0, 0, "1"]}}).encode(),
     None, 422, "base.orientation[3]", "valid number"),
    ("too many joints", "POST", "/v1/kinematics", json.dumps({"q": [0.0] * 65}).encode(), None, 422, "q", "at most 64"),
    ("null dq", "POST", "/v1/resolve", _resolve(dq=None), None, 422, "dq", "valid array"),
    ("batch item names its index", "POST", "/v1/resolve/batch",
     json.dumps({"requests": [resolve_body(), resolve_body(), resolve_body(twist=[0, 0, 1e9, 0, 0, 0])]}).encode(),
     None, 422, "requests[2].twist[2]", "less than or equal"),
    ("unknown robot in kinematics", "POST", "/v1/kinematics", json.dumps({"q": Q7, "robot": "r2d2"}).encode(), None,
     422, "robot", "unknown robot"),
    ("unknown robot path", "GET", "/v1/robots/r2d2", None, None, 404, "robot", "unknown robot"),
    ("format=xml", "POST", "/v1/simulate?format=xml", _sim(), None, 422, "format", "'json'"),
    ("max_points=1", "POST", "/v1/simulate?max_points=1", _sim(), None, 422, "max_points", "greater than or equal"),
    ("window reversed", "POST", "/v1/simulate", _sim(window=[30.0, 10.0]), None, 422, "window", "t1 <= t2"),
    ("target pose length", "POST", "/v1/simulate", _sim(target_pose=[1.0] * 5), None, 422, "target_pose", "at least 6"),
    ("unknown orientation convention", "POST", "/v1/simulate", _sim(orientation_convention="euler"), None, 422,
     "orientation_convention", "'rpy'"),
    ("unknown task", "POST", "/v1/simulate", _sim(task="velocity"), None, 422, "task", "'pose'"),
    ("zero duration", "POST", "/v1/simulate", _sim(duration=0.0), None, 422, "duration", "greater than 0"),
    ("control period 20 s", "POST", "/v1/simulate", _sim(control_period=20.0), None, 422, "control_period",
     "less than or equal"),
    ("coulomb underflows g", "POST", "/v1/simulate", _sim(friction={"coulomb": 5e-324}), None, 422,
     "friction.coulomb", "greater than or equal"),
    ("sigma0 overflows g", "POST", "/v1/simulate", _sim(friction={"sigma0": 5e-324}), None, 422,
     "friction.sigma0", "greater than or equal"),
    ("bristle range 2", "POST", "/v1/simulate", _sim(friction={"mode": "paper", "bristle_range": 2.0}), None, 422,
     "friction.bristle_range", "less than or equal"),
    ("seed 2^32", "POST", "/v1/simulate", _sim(seed=2**32), None, 422, "seed", "less than or equal"),
    ("fractional seed", "POST", "/v1/simulate", _sim(seed=1.5), None, 422, "seed", "valid integer"),
    ("nine resolvers", "POST", "/v1/compare", json.dumps({"resolvers": [{"resolver": "pinv"}] * 9}).encode(), None, 422,
     "resolvers", "at most 8"),
    ("label too long", "POST", "/v1/compare", json.dumps({"resolvers": [{"resolver": "pinv", "label": "x" * 65}]}).encode(),
     None, 422, "resolvers[0].label", "at most 64"),
    ("compare block mismatch", "POST", "/v1/compare",
     json.dumps({"resolvers": [{"resolver": "pinv", "gpm": {"lambda": -1.0}}]}).encode(), None, 422,
     "resolvers[0].gpm", "resolver is 'pinv'"),
]


def _send(client: httpx.Client, method, path, body, content_type) -> httpx.Response:
    headers = {} if body is None else {"content-type": content_type or "application/json"}
    return client.request(method, path, content=body, headers=headers)


def _assert_still_correct(client: httpx.Client, model) -> None:
    """A good resolve right after: 200, ok, and J* theta_dot = x_dot (eq. 4) checked here."""
    body = resolve_body("pinv")
    response = client.post("/v1/resolve", json=body)
    assert response.status_code == 200 and response.json()["status"] == "ok", response.text
    jacobian = model.generalized_jacobian(model.configuration(np.asarray(body["q"])))
    residual = np.linalg.norm(jacobian @ np.asarray(response.json()["dq"]) - np.asarray(body["twist"]))
    assert residual < 1e-10


@pytest.fixture(scope="module")
def http(bounded_server):
    with httpx.Client(base_url=bounded_server.url, timeout=30) as client:
        yield client


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_bad_input_is_a_named_4xx_over_http(http, paper_model, case):
    _, method, path, body, content_type, status, field, words = case
    response = _send(http, method, path, body, content_type)
    assert response.status_code == status, response.text
    assert response.headers["content-type"] == "application/problem+json"
    problem = response.json()
    assert problem["status"] == status and problem["instance"] == path.split("?")[0]
    assert field in [e["field"] for e in problem["errors"]], problem
    assert words.lower() in problem["detail"].lower(), problem["detail"]
    assert finite_everywhere(problem)
    assert "Traceback" not in response.text and "/work/" not in response.text and ".py" not in response.text
    _assert_still_correct(http, paper_model)


def test_catalogue_has_at_least_25_distinct_cases():
    assert len({c[0] for c in CASES}) == len(CASES) >= 25
    assert len({c[3] for c in CASES if c[3] is not None}) >= 25  # distinct bodies, not one body 25 times


def test_chunked_body_over_the_limit_is_413_on_the_wire(http, paper_model):
    # A streamed body has no Content-Length: the limit must be counted while it arrives.
    response = http.post("/v1/resolve", content=_chunks(2 << 20), headers={"content-type": "application/json"})
    assert response.status_code == 413, response.text
    assert response.json()["errors"][0]["field"] == "body"
    _assert_still_correct(http, paper_model)


def test_server_log_has_no_traceback_after_the_catalogue(bounded_server, http):
    assert http.get("/healthz").status_code == 200
    assert "Traceback" not in bounded_server.log()
