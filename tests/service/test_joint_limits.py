"""Joint limits over HTTP: the robot's limits block, unsafe requests answered safely, no loosening."""

import math

import numpy as np
import pytest

from tests.conftest import PAPER_Q0
from tests.service.conftest import resolve_body

LIMIT_FIELDS = {"position_lower", "position_upper", "velocity", "acceleration", "torque"}
#: the paper arm's documented defaults (solvers/robots/paper_arm.toml): +-300 deg, 10 deg/s
PAPER_POSITION, PAPER_SPEED = math.radians(300.0), math.radians(10.0)


@pytest.mark.parametrize("name", ["paper_arm", "paper_arm_urdf"])
def test_robot_shows_its_limits(client, name):
    limits = client.get(f"/v1/robots/{name}").json()["limits"]
    assert set(limits) == LIMIT_FIELDS
    assert limits["position_lower"] == pytest.approx([-PAPER_POSITION] * 7)
    assert limits["position_upper"] == pytest.approx([PAPER_POSITION] * 7)
    assert limits["velocity"] == pytest.approx([PAPER_SPEED] * 7)
    assert limits["acceleration"] is None and limits["torque"] is None  # the paper arm has none


@pytest.mark.parametrize("resolver", ["pinv", "gpm", "qp"])
def test_a_1000_m_per_s_twist_is_degraded_and_within_limits(client, resolver):
    response = client.post("/v1/resolve", json=resolve_body(resolver, twist=[1000.0, 0, 0, 0, 0, 0]))
    assert response.status_code == 200
    body = response.json()
    assert body["status"] == "degraded", body["diagnostics"]["notes"]
    assert max(abs(v) for v in body["dq"]) <= PAPER_SPEED * (1 + 1e-12)
    d = body["diagnostics"]
    assert d["limited_joints"] and any(note["code"].startswith("joint_limit") for note in d["notes"])
    if resolver != "qp":  # scaled uniformly: the path is kept, followed ~1500x more slowly
        assert 0.0 < d["limit_scale"] < 1e-3


def test_a_small_twist_is_ok_with_no_limit_acting(client):
    body = client.post("/v1/resolve", json=resolve_body("pinv")).json()
    assert body["status"] == "ok"
    assert body["diagnostics"]["limited_joints"] == [] and body["diagnostics"]["limit_scale"] == 1.0


@pytest.mark.parametrize("resolver", ["pinv", "gpm", "qp"])
def test_q_of_100_rad_is_failed_with_a_note_naming_the_joint(client, resolver):
    q = PAPER_Q0.tolist()
    q[2] = 100.0
    body = client.post("/v1/resolve", json=resolve_body(resolver, q=q)).json()
    assert body["status"] == "failed" and body["dq"] == [0.0] * 7
    assert body["diagnostics"]["limited_joints"] == [2]
    assert any(note["code"] == "outside_position_limits" and note["joints"] == [2] and "position limits" in note["message"]
               for note in body["diagnostics"]["notes"])


def test_a_request_may_tighten_the_velocity_limit(client):
    tight = [0.001] * 7
    body = client.post("/v1/resolve", json=resolve_body("gpm", limits={"velocity": tight})).json()
    assert body["status"] == "degraded"
    assert max(abs(v) for v in body["dq"]) <= 0.001 * (1 + 1e-12)


def test_position_limits_bound_the_step_over_the_control_period(client):
    """A joint 1 mrad under its upper limit may move at most gain * 1 mrad in one period."""
    q = PAPER_Q0.tolist()
    body = client.post("/v1/resolve", json=resolve_body(
        "pinv", q=q, twist=[0.5, 0.2, -0.1, 0.0, 0.05, 0.0], control_period=0.1, position_limit_gain=0.5,
        limits={"position_upper": [q[i] + 1e-3 for i in range(7)]},
    )).json()
    step = 0.1 * np.array(body["dq"])
    assert np.all(step <= 0.5e-3 + 1e-15), step
    assert body["status"] == "degraded" and body["diagnostics"]["limited_joints"]


@pytest.mark.parametrize(("limits", "field"), [
    ({"velocity": [1.0] * 7}, "limits.velocity"),
    ({"position_lower": [-7.0] * 7}, "limits.position_lower"),
    ({"position_upper": [6.0] * 7}, "limits.position_upper"),
])
def test_loosening_a_limit_is_a_422_naming_the_field(client, limits, field):
    response = client.post("/v1/resolve", json=resolve_body("qp", limits=limits))
    assert response.status_code == 422
    problem = response.json()
    assert field in [e["field"] for e in problem["errors"]], problem
    assert "never loosen" in problem["detail"]


def test_loosening_inside_a_batch_names_the_item(client):
    body = {"requests": [resolve_body("pinv"), resolve_body("pinv", limits={"velocity": [1.0] * 7})]}
    response = client.post("/v1/resolve/batch", json=body)
    assert response.status_code == 422
    assert "requests[1].limits.velocity" in [e["field"] for e in response.json()["errors"]]


@pytest.mark.parametrize(("limits", "field"), [
    ({"velocity": [0.1] * 3}, "limits.velocity"),
    ({"velocity": [-0.1] * 7}, "limits.velocity"),
])
def test_malformed_limits_are_a_422_naming_the_field(client, limits, field):
    response = client.post("/v1/resolve", json=resolve_body("pinv", limits=limits))
    assert response.status_code == 422
    assert field in [e["field"] for e in response.json()["errors"]], response.json()


def test_simulate_keeps_every_command_within_tightened_limits(client):
    slow = math.radians(2.0)
    response = client.post("/v1/simulate?max_points=500", json={
        "resolver": "pinv", "duration": 8.0, "window": [1.0, 7.0], "limits": {"velocity": [slow] * 7}})
    assert response.status_code == 200
    body = response.json()
    dq = np.array(body["series"]["dq"])
    assert np.abs(dq).max() <= slow * (1 + 1e-12)
    summary = body["summary"]
    assert sum(summary["limit_time_s"]) > 0.0 and summary["goal_reached"] is False
    assert summary["statuses"]["degraded"] > 0


def test_simulate_and_compare_refuse_looser_limits(client):
    for path, body in (("/v1/simulate", {"resolver": "pinv"}), ("/v1/compare", {"resolvers": [{"resolver": "pinv"}]})):
        response = client.post(path, json={**body, "limits": {"position_upper": [10.0] * 7}})
        assert response.status_code == 422
        assert "limits.position_upper" in [e["field"] for e in response.json()["errors"]]


def test_a_control_period_too_short_to_bound_is_a_422(client):
    """gain / h must stay finite: at h = 1e-320 s a joint exactly at its limit would get inf * 0."""
    response = client.post("/v1/resolve", json=resolve_body("pinv", control_period=1e-320))
    assert response.status_code == 422
    assert "control_period" in [e["field"] for e in response.json()["errors"]]
