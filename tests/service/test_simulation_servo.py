"""The servo plant over HTTP: selected per run, echoed in the scenario, series to recompute the metrics
from; a servo run stops on the job deadline and on cancel as a kinematic one does."""

import time

import numpy as np
import pytest

from schemas.simulation import SimulateResponse
from tests.service.conftest import finite_everywhere, make_client

SHORT = {"duration": 4.0, "control_period": 0.05}


def test_simulate_on_the_servo_plant_echoes_it_and_returns_command_and_measurement(client):
    body = {"resolver": "qp", "plant": "servo", "physics_step": 2e-4, "servo": {"bandwidth": 40.0, "torque_limit": 150.0},
            **SHORT}
    response = client.post("/v1/simulate?max_points=1000", json=body)
    assert response.status_code == 200, response.text
    data = response.json()
    SimulateResponse.model_validate(data)
    assert finite_everywhere(data)
    scenario = data["scenario"]
    assert scenario["plant"] == "servo" and scenario["physics_step"] == 2e-4
    assert scenario["servo"]["bandwidth"] == 40.0 and scenario["servo"]["torque_limit"] == 150.0
    series = data["series"]
    dq, dq_cmd = np.asarray(series["dq"]), np.asarray(series["dq_cmd"])
    assert dq.shape == dq_cmd.shape and not np.array_equal(dq, dq_cmd)
    # The summary is recomputable from the series alone (here: no decimation).
    window = (np.asarray(series["t"]) >= scenario["window"][0] - 1e-9) & (np.asarray(series["t"]) <= scenario["window"][1] + 1e-9)
    rms = np.sqrt(np.mean((dq - dq_cmd)[window] ** 2))
    assert data["summary"]["joint_velocity_error_rms"] == pytest.approx(rms, rel=1e-9)
    assert np.abs(np.asarray(series["tau"])).max() <= 150.0 + 1e-9
    for name in ("base_position", "base_orientation", "base_velocity", "ee_position", "ee_orientation"):
        assert len(series[name]) == len(series["t"])


def test_compare_takes_the_plant(client):
    body = {"plant": "servo", "resolvers": [{"resolver": "pinv"}, {"resolver": "gpm"}], **SHORT}
    response = client.post("/v1/compare", json=body)
    assert response.status_code == 200, response.text
    data = response.json()
    assert data["scenario"]["plant"] == "servo"
    assert all("stick_events" in r["summary"] and "ee_position_error_rms" in r["summary"] for r in data["results"])


@pytest.mark.parametrize(
    "fields, field",
    [
        ({"plant": "hydraulic"}, "plant"),
        ({"servo": {"bandwidth": -1.0}}, "servo.bandwidth"),
        ({"servo": {"torque_limit": [1.0, 2.0]}}, "servo.torque_limit"),
        ({"servo": {"torque_limit": [1.0, 2.0, "x"]}}, "servo.torque_limit[2]"),  # the entry, not pydantic's member names
        ({"servo": {"integral_time": 0.0}}, "servo.integral_time"),
        ({"servo": {"dq_now": "guess"}}, "servo.dq_now"),
        ({"physics_step": 0.5}, "physics_step"),
        ({"physics_step": 0.0}, "physics_step"),
        ({"friction_scale": [1.0, 1.0]}, "friction_scale"),
        ({"plant": "servo", "friction_scale": [1.0] * 6 + [0.0]}, "friction_scale"),  # sigma0 = 0: no bristle dynamics
    ],
)
def test_bad_servo_fields_are_422_naming_the_field(client, fields, field):
    response = client.post("/v1/simulate", json={"resolver": "pinv", **SHORT, **fields})
    assert response.status_code == 422, response.text
    assert field in [e["field"] for e in response.json()["errors"]]


def test_a_run_over_the_physics_step_bound_is_refused_up_front(client):
    body = {"resolver": "pinv", "plant": "servo", "duration": 40.0, "control_period": 0.1, "physics_step": 1e-6}
    response = client.post("/v1/simulate", json=body)
    assert response.status_code == 422, response.text
    problem = response.json()
    assert "physics_step" in [e["field"] for e in problem["errors"]]
    assert "4000000" in problem["detail"]


#: The paper's 40 s on the servo plant at the 4e6 physics-step bound (10 us steps): seconds of compiled work.
LONG_SERVO = {"resolver": "pinv", "plant": "servo", "duration": 40.0, "physics_step": 1e-5}


def test_a_servo_run_past_the_job_time_limit_is_a_503():
    """As a kinematic run (tests/service/test_jobs.py): stopped between control steps, 503 job_timeout."""
    with make_client(job_timeout_seconds=0.05) as timed_out:
        response = timed_out.post("/v1/simulate?max_points=2", json=LONG_SERVO)
    assert response.status_code == 503, response.text
    problem = response.json()
    assert problem["detail"].startswith("the run exceeded the 0.05 s job time limit")
    assert [e["type"] for e in problem["errors"]] == ["job_timeout"]
    assert response.headers["retry-after"]


def test_a_running_servo_job_is_cancelled(tmp_path):
    """As a kinematic job (tests/service/test_queued_jobs.py): DELETE stops it mid-run, no result."""
    with make_client(data_dir=str(tmp_path / "data")) as client:
        location = client.post("/v1/simulate/jobs?max_points=2", json=LONG_SERVO).headers["location"]
        deadline = time.monotonic() + 60
        while client.get(location).json()["state"] == "queued" and time.monotonic() < deadline:
            time.sleep(0.02)
        assert client.get(location).json()["state"] == "running"
        assert client.delete(location).status_code == 200
        while (status := client.get(location).json())["state"] == "running" and time.monotonic() < deadline:
            time.sleep(0.05)
    assert status["state"] == "cancelled" and status["result"] is None and status["progress"] < 1.0
