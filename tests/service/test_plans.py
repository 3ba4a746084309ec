"""Plans over HTTP: POST /v1/plan and /v1/plan/jobs, GET /v1/plan/{plan_id}, following a plan over
/v1/stream, and ``"qp": {"sign_policy": "plan"}`` on /v1/simulate, /v1/compare and /v1/resolve.

A plan replayed through /v1/stream from the simulator's states gives the simulator's commands to
1e-12 (kinematic and servo plant); a plan is the simulator's run of its answers; bad requests are
422s naming the field; an unknown plan id is a 404, on GET and on a stream's opening (error frame,
close 1008); a plan survives a restart of the server.
"""

from __future__ import annotations

import json
import time

import numpy as np
import pytest
from starlette.websockets import WebSocketDisconnect

from solvers.model import FreeFloatingModel
from solvers.planning import Plan
from solvers.resolvers import make_resolver
from solvers.resolvers.qp import QpParameters
from solvers.simulation import Scenario, simulate
from solvers.sweep.plan import reachable_pose
from tests.service.conftest import make_client
from tests.service.test_replay import TOLERANCE, replay_steps

#: The /v1 routes of this file (tests/service/test_security.py counts them as covered).
PLAN_ROUTES = ("/v1/plan", "/v1/plan/jobs", "/v1/plan/{plan_id}")
SEARCH = {"beam_width": 12, "grid": 3, "passes": 2}


def _goal(model) -> list[float]:
    base = Scenario(duration=6.0)
    return list(reachable_pose(model, base, np.random.default_rng(11).uniform(-0.2, 0.2, model.dof)))


@pytest.fixture(scope="module")
def model():
    return FreeFloatingModel()


@pytest.fixture(scope="module")
def body(model) -> dict:
    """A short plan request: 6 s, window [0.45, 5.55] s with 1 s ramps, a goal near the start."""
    return {"duration": 6.0, "window_blend": 1.0, "target_pose": _goal(model), "search": SEARCH}


@pytest.fixture(scope="module")
def plan_client(tmp_path_factory):
    # no server-side qp time limit: a step over it on a loaded machine would fall back to another backend
    with make_client(data_dir=str(tmp_path_factory.mktemp("plans")), resolve_qp_time_limit_seconds=None) as client:
        yield client


@pytest.fixture(scope="module")
def planned(plan_client, body) -> dict:
    response = plan_client.post("/v1/plan", json=body)
    assert response.status_code == 200, response.text
    return response.json()


def test_a_plan_is_the_simulators_run_of_its_answers_and_is_stored(plan_client, planned, model):
    series, summary = planned["series"], planned["summary"]
    assert set(planned) >= {"plan_id", "series", "summary", "search", "scenario", "joint_names"}
    assert len(series["t"]) == 61 and len(series["dq_cmd"][0]) == model.dof
    assert planned["search"]["beam_width"] == 12 and planned["search"]["passes"]
    assert summary["max_task_residual"] < 1e-9 and summary["velocity_jumps"] == 0
    change = np.abs(np.diff(np.array(series["dq_cmd"]), axis=0)).max() / 0.1
    assert change <= planned["max_acceleration"] * (1 + 1e-9)  # ramps included
    plan = Plan.from_dict(planned)
    scenario = Scenario.from_dict(planned["scenario"])
    run = simulate(model, scenario, make_resolver("qp", QpParameters(sign_policy="plan")), plan=plan)
    assert np.abs(run.series["dq_cmd"] - np.array(series["dq_cmd"])).max() <= TOLERANCE
    assert plan_client.get(f"/v1/plan/{planned['plan_id']}").json() == planned


def _stream(client, opening: dict, steps: list[dict]) -> np.ndarray:
    with client.websocket_connect("/v1/stream") as ws:
        ws.send_text(json.dumps(opening))
        opened = ws.receive_json()
        assert opened["opened"]["parameters"]["sign_policy"] == "plan", opened
        ws.send_text(json.dumps({"steps": steps}))
        results = ws.receive_json()["results"]
    assert [r["k"] for r in results] == list(range(len(steps)))
    return np.array([r["dq"] for r in results])


@pytest.mark.parametrize("plant", ["kinematic", "servo"])
def test_a_plan_followed_over_the_stream_gives_the_simulators_commands(plan_client, planned, model, plant):
    scenario = Scenario.from_dict(planned["scenario"]).with_changes(plant=plant)
    run = simulate(model, scenario, make_resolver("qp", QpParameters(sign_policy="plan")),
                   plan=Plan.from_dict(planned))
    served = _stream(plan_client, {"resolver": "qp", "plan": planned["plan_id"], "control_period": 0.1},
                     replay_steps(run))
    assert np.abs(served - run.series["dq_cmd"]).max() <= TOLERANCE


def test_an_unknown_plan_is_a_404_on_get_and_closes_a_stream_with_1008(plan_client):
    response = plan_client.get("/v1/plan/no-such-plan")
    assert response.status_code == 404
    assert response.json()["errors"][0]["field"] == "id"
    with plan_client.websocket_connect("/v1/stream") as ws:
        ws.send_text(json.dumps({"resolver": "qp", "plan": "no-such-plan"}))
        error = ws.receive_json()["error"]
        assert error["status"] == 404 and error["errors"][0]["field"] == "plan"
        with pytest.raises(WebSocketDisconnect) as closed:
            ws.receive_text()
    assert closed.value.code == 1008


@pytest.mark.parametrize("opening,field", [
    ({"resolver": "pinv"}, "resolver"),
    ({"resolver": "qp", "control_period": 0.05}, "control_period"),
    ({"resolver": "qp", "qp": {"sign_policy": "interval"}}, "qp.sign_policy"),
    ({"resolver": "qp", "qp": {"max_acceleration": 0.2}}, "qp.max_acceleration"),
    ({"resolver": "qp", "robot": "paper_arm_urdf"}, "robot"),
])
def test_a_stream_opening_that_does_not_fit_its_plan_names_the_field(plan_client, planned, opening, field):
    with plan_client.websocket_connect("/v1/stream") as ws:
        ws.send_text(json.dumps({**opening, "plan": planned["plan_id"]}))
        error = ws.receive_json()["error"]
        assert error["errors"][0]["field"] == field, error
        with pytest.raises(WebSocketDisconnect) as closed:
            ws.receive_text()
    assert closed.value.code == 1008


@pytest.mark.parametrize("change,field", [
    ({"search": {"beam_width": 513}}, "search.beam_width"),
    ({"search": {"beam_width": 0}}, "search.beam_width"),
    ({"search": {"grid": 1}}, "search.grid"),
    ({"search": {"grid": 10}}, "search.grid"),
    ({"search": {"passes": 6}}, "search.passes"),
    ({"search": {"torque_ratio": 0.5}}, "search.torque_ratio"),
    ({"search": {"cell": 1.0}}, "search.cell"),
    ({"max_acceleration": 0.0}, "max_acceleration"),
    ({"duration": 4000.0, "search": {}}, "duration"),
    ({"control_period": 0.01, "duration": 40.0, "search": {"beam_width": 512}}, "search.beam_width"),
    ({"task": "position"}, "task"),
    ({"stribeck_velocity": [3e-3, 3e-3, 3e-3, 3e-3, 3e-3, 3e-3, 4e-3]}, "stribeck_velocity"),
    ({"window": [3.0, 2.0]}, "window"),
])
def test_bad_plan_requests_are_422_naming_the_field(plan_client, body, change, field):
    response = plan_client.post("/v1/plan", json={**body, **change})
    assert response.status_code == 422, response.text
    assert response.json()["errors"][0]["field"] == field
    queued = plan_client.post("/v1/plan/jobs", json={**body, **change})
    assert queued.status_code == 422 and queued.json()["errors"][0]["field"] == field


def test_a_queued_plan_is_the_synchronous_answer_and_survives_a_restart(tmp_path, body, planned):
    data = str(tmp_path / "data")
    with make_client(data_dir=data, resolve_qp_time_limit_seconds=None) as client:
        response = client.post("/v1/plan/jobs", json=body)
        assert response.status_code == 202 and response.json()["kind"] == "plan"
        location = response.headers["Location"]
        deadline = time.monotonic() + 120
        while (status := client.get(location).json())["state"] not in ("done", "failed"):
            assert time.monotonic() < deadline
            time.sleep(0.2)
        assert status["state"] == "done", status
        plan_id = status["result"]["plan_id"]
        assert status["links"]["plan"].endswith(f"/v1/plan/{plan_id}")
        made = client.post("/v1/plan", json=body).json()
    with make_client(data_dir=data) as restarted:  # a new server on the same store
        for stored in (plan_id, made["plan_id"]):
            again = restarted.get(f"/v1/plan/{stored}")
            assert again.status_code == 200
            assert again.json()["series"] == planned["series"]  # deterministic: the same plan each time


def test_simulate_and_compare_with_the_plan_policy_plan_first(plan_client, body, planned):
    scenario = {key: value for key, value in body.items() if key != "search"}
    small = {"resolver": "qp", "qp": {"sign_policy": "plan"}, **scenario}
    response = plan_client.post("/v1/simulate?max_points=100", json=small)
    assert response.status_code == 200, response.text
    summary = response.json()["summary"]
    assert summary["velocity_jumps"] == 0 and summary["max_task_residual"] < 1e-9
    compare = plan_client.post("/v1/compare", json={**{k: v for k, v in small.items() if k not in ("resolver", "qp")},
                                                    "resolvers": [{"resolver": "qp"}, {"resolver": "qp", "label": "plan",
                                                                                        "qp": {"sign_policy": "plan"}}]})
    assert compare.status_code == 200, compare.text
    assert [r["label"] for r in compare.json()["results"]] == ["qp", "plan"]
    too_long = plan_client.post("/v1/simulate", json={**small, "duration": 2000.0, "control_period": 0.1})
    assert too_long.status_code == 422 and too_long.json()["errors"][0]["field"] == "duration"


def test_one_resolve_with_the_plan_policy_answers_as_interval(plan_client):
    from tests.service.conftest import resolve_body

    plain = plan_client.post("/v1/resolve", json=resolve_body("qp")).json()
    planned = plan_client.post("/v1/resolve", json=resolve_body("qp", qp={"sign_policy": "plan"})).json()
    assert planned["dq"] == plain["dq"]
    bad = plan_client.post("/v1/resolve", json=resolve_body("qp", qp={"sign_policy": "plan", "max_acceleration": None}))
    assert bad.status_code == 422 and bad.json()["errors"][0]["field"] == "qp.sign_policy"
    relaxed = plan_client.post("/v1/resolve",
                               json=resolve_body("qp", qp={"sign_policy": "plan", "task_tolerance": 1e-3}))
    assert relaxed.status_code == 422 and relaxed.json()["errors"][0]["field"] == "qp.task_tolerance"


def test_a_plan_belongs_to_the_api_key_that_made_it(tmp_path, body):
    """Another key gets the unknown-id 404, on GET, on its job and on a stream's opening; a
    queued plan likewise."""
    a, b = {"X-API-Key": "key-of-client-a-0123456789"}, {"X-API-Key": "key-of-client-b-9876543210"}
    keys = [a["X-API-Key"], b["X-API-Key"]]
    short = {**body, "search": {"beam_width": 4, "grid": 2, "passes": 1}}
    with make_client(data_dir=str(tmp_path), api_keys=keys, resolve_qp_time_limit_seconds=None) as client:
        made = client.post("/v1/plan", json=short, headers=a)
        assert made.status_code == 200, made.text
        plan_id = made.json()["plan_id"]
        assert client.get(f"/v1/plan/{plan_id}", headers=a).status_code == 200
        other = client.get(f"/v1/plan/{plan_id}", headers=b)
        assert other.status_code == 404 and other.json()["errors"][0]["field"] == "id"
        assert client.get(f"/v1/jobs/{plan_id}", headers=b).status_code == 404
        with client.websocket_connect("/v1/stream", headers=b) as ws:
            ws.send_text(json.dumps({"resolver": "qp", "plan": plan_id}))
            error = ws.receive_json()["error"]
            assert error["status"] == 404 and error["errors"][0]["field"] == "plan"
        queued = client.post("/v1/plan/jobs", json=short, headers=a)
        assert queued.status_code == 202, queued.text
        assert client.get(f"/v1/jobs/{queued.json()['id']}", headers=b).status_code == 404
        assert client.get(f"/v1/jobs/{queued.json()['id']}", headers=a).status_code == 200
