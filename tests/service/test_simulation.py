"""POST /v1/simulate and /v1/compare: JSON, CSV and PNG outputs, checked against the kinematics
(the series integrate, the manoeuvre reaches the paper's goal)."""

import csv
import io

import numpy as np

from schemas.simulation import CompareResponse, SimulateResponse
from tests.service.conftest import finite_everywhere, make_client

PAPER_GOAL = np.array([9.5, 0.0, 3.0])


def test_simulate_json_reaches_the_goal_and_integrates(client):
    response = client.post("/v1/simulate?max_points=401", json={"resolver": "gpm"})
    assert response.status_code == 200, response.text
    data = response.json()
    SimulateResponse.model_validate(data)
    assert finite_everywhere(data)
    series = data["series"]
    t, q, dq = np.asarray(series["t"]), np.asarray(series["q"]), np.asarray(series["dq"])
    assert t[0] == 0.0 and t[-1] == 40.0 and len(t) == 401
    # Explicit Euler on the joints: q_{k+1} = q_k + h dq_k (paper's t_0 = 0.1 s step).
    np.testing.assert_allclose(np.diff(q, axis=0), 0.1 * dq[:-1], atol=1e-12)
    np.testing.assert_allclose(series["ee_position"][-1], PAPER_GOAL, atol=5e-3)
    assert data["summary"]["final_position_error"] < 5e-3
    assert set(series["status"]) <= {"ok", "degraded", "failed"}
    assert data["scenario"]["stribeck_velocity"] == np.deg2rad(0.2)


def test_decimation_keeps_the_last_sample(client):
    data = client.post("/v1/simulate?max_points=10", json={"resolver": "pinv"}).json()
    t = data["series"]["t"]
    assert len(t) <= 11 and t[-1] == 40.0


def test_overrides_reach_the_simulator(client):
    body = {"resolver": "pinv", "duration": 4.0, "control_period": 0.05, "stribeck_velocity": 0.01,
            "friction": {"mode": "none"}, "task": "position"}
    data = client.post("/v1/simulate?max_points=1000", json=body).json()
    scenario = data["scenario"]
    assert scenario["duration"] == 4.0 and scenario["control_period"] == 0.05
    assert scenario["window"] == [0.3, 3.7]  # paper's [3, 37] of 40 s, in proportion
    assert scenario["friction"]["mode"] == "none" and scenario["task"] == "position"
    assert np.allclose(data["series"]["friction"], 0.0)
    assert len(data["series"]["t"]) == 81


def test_csv_by_query_and_png_by_accept(client):
    response = client.post("/v1/simulate?format=csv&max_points=5", json={"resolver": "pinv"})
    assert response.status_code == 200 and response.headers["content-type"].startswith("text/csv")
    rows = list(csv.reader(io.StringIO(response.text)))
    assert rows[0][0] == "t_s" and "tau_joint1_N_m" in rows[0] and len(rows) - 1 <= 6
    assert float(rows[-1][0]) == 40.0
    png = client.post("/v1/simulate", json={"resolver": "pinv"}, headers={"Accept": "image/png"})
    assert png.status_code == 200 and png.headers["content-type"] == "image/png"
    assert png.content[:8] == b"\x89PNG\r\n\x1a\n"


def test_compare_keeps_order_and_variants(client):
    body = {"resolvers": [{"resolver": "pinv"}, {"resolver": "gpm"}, {"resolver": "gpm", "gpm": {"lambda": -5.0}},
                          {"resolver": "qp", "label": "slack-qp"}]}
    response = client.post("/v1/compare", json=body)
    assert response.status_code == 200, response.text
    data = CompareResponse.model_validate(response.json())
    assert [r.label for r in data.results] == ["pinv", "gpm", "gpm#2", "slack-qp"]
    assert [r.resolver for r in data.results] == ["pinv", "gpm", "gpm", "qp"]
    assert data.results[1].summary != data.results[2].summary  # lambda reached the resolver
    single = client.post("/v1/simulate?max_points=2", json={"resolver": "gpm"}).json()["summary"]
    assert data.results[1].summary["low_speed_fraction"] == single["low_speed_fraction"]


def test_compare_png(client):
    response = client.post("/v1/compare?format=png", json={"resolvers": [{"resolver": "pinv"}, {"resolver": "gpm"}]})
    assert response.status_code == 200 and response.content[:4] == b"\x89PNG"


def test_max_points_is_capped_by_the_server_setting(client):
    # The series a request may ask for is capped (200,001 samples would take ~300 MB to build).
    long_run = {"resolver": "pinv", "duration": 4000.0}  # 40001 samples; refused before it runs
    response = client.post("/v1/simulate?max_points=20001", json=long_run)
    assert response.status_code == 422, response.text[:300]
    assert response.json()["errors"][0]["field"] == "max_points"
    assert "20000" in response.json()["detail"]
    with make_client(max_series_points=10) as small:
        refused = small.post("/v1/simulate?format=csv&max_points=11", json={"resolver": "pinv"})
        assert refused.status_code == 422 and refused.json()["errors"][0]["field"] == "max_points"
        accepted = small.post("/v1/simulate?format=csv&max_points=10", json={"resolver": "pinv"})
        assert accepted.status_code == 200
        assert 2 <= len(accepted.text.strip().splitlines()) - 1 <= 11  # header + about 10 samples
        # A run shorter than max_points keeps only its own samples, which is what is bounded.
        short = small.post("/v1/simulate?format=csv&max_points=1000",
                           json={"resolver": "pinv", "duration": 0.5, "control_period": 0.1})
        assert short.status_code == 200 and len(short.text.strip().splitlines()) - 1 == 6


def test_the_published_schema_accepts_a_body_without_resolver_and_refuses_an_unknown_one(app):
    """The OpenAPI document is what clients and the fuzzer validate against: a simulate body
    without ``resolver`` (it means qp) is valid there, an unknown resolver is not, a compare entry
    still needs one, and stribeck_velocity is a number or a per-joint list of them."""
    import jsonschema

    openapi = app.openapi()

    def validator(name):
        schema = {"$ref": f"#/components/schemas/{name}", "components": openapi["components"]}
        return jsonschema.Draft202012Validator(schema)

    simulate = validator("SimulateRequest")
    for body in ({}, {"robot": "panda"}, {"resolver": "qp", "qp": {"margin": 0.2}}, {"resolver": "gpm"},
                 {"stribeck_velocity": [0.0035] * 7 + [0.002]}, {"stribeck_velocity": 0.01}):
        assert simulate.is_valid(body), body
    for body in ({"resolver": "nope"}, {"resolver": None}, {"gpm": {}}, {"resolver": "pinv", "qp": {}},
                 {"stribeck_velocity": [0.0]}, {"stribeck_velocity": []}, {"stribeck_velocity": "0.01"}):
        assert not simulate.is_valid(body), body
    compare = validator("CompareRequest")
    assert compare.is_valid({"resolvers": [{"resolver": "pinv"}]})
    assert not compare.is_valid({"resolvers": [{}]})


def test_a_body_without_resolver_runs_qp_and_says_so(client):
    """{} is the paper's manoeuvre with the qp resolver: the same run as naming it."""
    bare = client.post("/v1/simulate?max_points=2", json={"duration": 4.0})
    named = client.post("/v1/simulate?max_points=2", json={"resolver": "qp", "duration": 4.0})
    assert bare.status_code == 200, bare.text
    assert bare.json()["resolver"] == "qp" and bare.json()["joint_units"] == ["rad/s"] * 7
    timing = ("wall_time_s", "solve_time_us")
    assert ({k: v for k, v in bare.json()["summary"].items() if k not in timing}
            == {k: v for k, v in named.json()["summary"].items() if k not in timing})
    entry = client.post("/v1/compare", json={"resolvers": [{"label": "no resolver"}]})
    assert entry.status_code == 422 and entry.json()["errors"][0]["field"] == "resolvers[0].resolver"


def test_the_preview_policy_looks_ahead_in_simulate_and_answers_as_interval_on_resolve(client):
    """qp.sign_policy 'preview' over HTTP: a simulation plans along the path (fewer samples below
    v_s than 'interval' on the paper scenario: 1.55 % against 2.18 % at 0.1 s, measured), while a
    one-step /v1/resolve answer is the interval policy's, bit for bit."""
    from tests.service.conftest import resolve_body

    runs = {policy: client.post("/v1/simulate?max_points=2", json={"resolver": "qp", "qp": {"sign_policy": policy}})
            for policy in ("interval", "preview")}
    for response in runs.values():
        assert response.status_code == 200, response.text
    below = {policy: r.json()["summary"]["low_speed_fraction"] for policy, r in runs.items()}
    assert below["preview"] < below["interval"]
    answers = {policy: client.post("/v1/resolve", json=resolve_body("qp", qp={"sign_policy": policy})).json()
               for policy in ("interval", "preview")}
    assert answers["preview"]["dq"] == answers["interval"]["dq"]
    assert answers["preview"]["status"] == answers["interval"]["status"]
