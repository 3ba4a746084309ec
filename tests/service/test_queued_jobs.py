"""Queued runs: POST /v1/simulate/jobs and /v1/compare/jobs, GET and DELETE /v1/jobs/{id}.

202 + Location, the states a job goes through, a result equal to the synchronous answer, cancel,
the queue bound (429 + Retry-After) and the running bound shared with the synchronous routes,
404 for an unknown id, and results that survive a restart and a killed server."""

import json
import signal
import sqlite3
import time

import httpx
import pytest

from tests.reliability.server import LocalServer
from tests.service.conftest import make_client

#: Per-run timings: the only part of a summary that differs between two runs of one scenario.
TIMINGS = ("wall_time_s", "solve_time_us")
#: The /v1 routes of this file (tests/service/test_security.py counts them as covered).
JOB_ROUTES = ("/v1/simulate/jobs", "/v1/compare/jobs", "/v1/jobs/{job_id}")
SHORT = {"resolver": "qp", "duration": 4.0}
#: 160,000 control steps (the compiled loop's pinv: seconds of work), long enough to be seen
#: running and to be cancelled.
LONG = {"resolver": "pinv", "duration": 4000.0, "control_period": 0.025}
FINAL = ("done", "failed", "cancelled")


def without_timings(value):
    if isinstance(value, dict):
        return {k: without_timings(v) for k, v in value.items() if k not in TIMINGS}
    if isinstance(value, list):
        return [without_timings(v) for v in value]
    return value


def jobs_client(tmp_path, **settings):
    return make_client(data_dir=str(tmp_path / "data"), **settings)


def follow(client, location, until=FINAL, timeout=240.0, seen=None):
    """Poll a job until its state is in ``until``; ``seen`` collects (state, progress) on the way."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        status = client.get(location).json()
        if seen is not None:
            seen.append((status["state"], status["progress"]))
        if status["state"] in until:
            return status
        time.sleep(0.05)
    raise AssertionError(f"job still {status['state']} after {timeout} s: {status}")


def test_simulate_job_is_accepted_runs_and_answers_the_synchronous_body(tmp_path):
    with jobs_client(tmp_path) as client:
        created = client.post("/v1/simulate/jobs?max_points=50", json=SHORT)
        assert created.status_code == 202, created.text
        job = created.json()
        assert created.headers["location"] == f"/v1/jobs/{job['id']}"
        assert job["kind"] == "simulate" and job["state"] in ("queued", "running") and job["result"] is None
        seen = []
        status = follow(client, created.headers["location"], seen=seen)
        assert status["state"] == "done" and status["progress"] == 1.0 and status["error"] is None
        # queued -> running -> done, in that order, progress never going back
        order = {"queued": 0, "running": 1, "done": 2}
        states = [order[state] for state, _ in seen]
        assert states == sorted(states)
        progress = [p for _, p in seen]
        assert progress == sorted(progress) and all(0.0 <= p <= 1.0 for p in progress)

        synchronous = client.post("/v1/simulate?max_points=50", json=SHORT)
        assert synchronous.status_code == 200
        assert status["result"].keys() == synchronous.json().keys()
        assert without_timings(status["result"]) == without_timings(synchronous.json())
        assert len(status["result"]["series"]["t"]) <= 51  # max_points reached the job


def test_compare_job_answers_the_synchronous_body(tmp_path):
    body = {"duration": 4.0, "resolvers": [{"resolver": "pinv"}, {"resolver": "qp", "label": "slack"}]}
    with jobs_client(tmp_path) as client:
        created = client.post("/v1/compare/jobs", json=body)
        assert created.status_code == 202, created.text
        status = follow(client, created.headers["location"])
        assert status["state"] == "done" and status["kind"] == "compare"
        synchronous = client.post("/v1/compare", json=body).json()
        assert without_timings(status["result"]) == without_timings(synchronous)
        assert [r["label"] for r in status["result"]["results"]] == ["pinv", "slack"]


def test_bad_body_is_422_naming_the_field_and_queues_nothing(tmp_path):
    with jobs_client(tmp_path) as client:
        bad = client.post("/v1/simulate/jobs", json={"resolver": "pinv", "control_period": 0.3})
        assert bad.status_code == 422 and bad.json()["errors"][0]["field"] == "control_period"
        bad = client.post("/v1/compare/jobs", json={"resolvers": [{"resolver": "nope"}]})
        assert bad.status_code == 422 and bad.json()["errors"][0]["field"] == "resolvers[0].resolver"
        too_many_points = client.post("/v1/simulate/jobs?max_points=100000", json={"resolver": "pinv", "duration": 4000.0})
        assert too_many_points.status_code == 422 and too_many_points.json()["errors"][0]["field"] == "max_points"
    path = tmp_path / "data" / "jobs.sqlite"
    if path.exists():
        with sqlite3.connect(path) as db:
            assert db.execute("SELECT COUNT(*) FROM jobs").fetchone()[0] == 0


def test_unknown_job_is_404_naming_the_id(tmp_path):
    with jobs_client(tmp_path) as client:
        for method in ("GET", "DELETE"):
            missing = client.request(method, "/v1/jobs/no-such-job")
            assert missing.status_code == 404 and missing.json()["errors"][0]["field"] == "id"
        job = client.post("/v1/simulate/jobs", json=SHORT).json()
        follow(client, f"/v1/jobs/{job['id']}")
        # a simulation is a job, not a sweep
        assert client.get(f"/v1/sweeps/{job['id']}").status_code == 404


def test_cancel_stops_a_running_job_and_a_queued_one(tmp_path):
    with jobs_client(tmp_path, max_jobs=1) as client:
        running = client.post("/v1/simulate/jobs?max_points=2", json=LONG).headers["location"]
        queued = client.post("/v1/simulate/jobs?max_points=2", json=LONG).headers["location"]
        follow(client, running, until=("running",))
        assert client.get(queued).json()["state"] == "queued"  # one slot: the second waits

        cancelled = client.delete(queued)
        assert cancelled.status_code == 200 and cancelled.json()["state"] == "cancelled"  # at once
        assert client.delete(running).status_code == 200
        status = follow(client, running)
        assert status["state"] == "cancelled" and status["result"] is None and status["progress"] < 1.0
        time.sleep(0.5)
        assert client.get(queued).json()["state"] == "cancelled"  # nobody ran it afterwards

        done = client.post("/v1/simulate/jobs", json=SHORT).headers["location"]
        follow(client, done)
        after = client.delete(done)  # a finished job stays as it is
        assert after.status_code == 200 and after.json()["state"] == "done" and after.json()["result"] is not None


def test_jobs_wait_for_the_running_bound_and_the_queue_bound_is_429(tmp_path):
    with jobs_client(tmp_path, max_jobs=1, max_queued_jobs=1, retry_after_seconds=3) as client:
        first = client.post("/v1/simulate/jobs?max_points=2", json=LONG).headers["location"]
        follow(client, first, until=("running",))
        # The job holds the only slot of the request pool: a synchronous run is refused at once,
        # as before, while a queued one waits its turn.
        refused = client.post("/v1/simulate?max_points=2", json=SHORT)
        assert refused.status_code == 429 and "/v1/simulate/jobs" in refused.json()["detail"]
        waiting = client.post("/v1/simulate/jobs", json=SHORT)
        assert waiting.status_code == 202 and waiting.json()["state"] == "queued"
        full = client.post("/v1/compare/jobs", json={"duration": 4.0, "resolvers": [{"resolver": "pinv"}]})
        assert full.status_code == 429, full.text
        assert full.headers["retry-after"] == "3" and full.headers["content-type"] == "application/problem+json"
        assert full.json()["errors"][0]["type"] == "queue_full" and "max_queued_jobs" in full.json()["detail"]
        client.delete(first)
        status = follow(client, waiting.headers["location"])
        assert status["state"] == "done"  # it ran once the slot was free


def test_finished_results_survive_a_restart_and_an_interrupted_job_runs_again(tmp_path):
    with jobs_client(tmp_path) as client:
        finished = client.post("/v1/simulate/jobs?max_points=20", json=SHORT).headers["location"]
        before = follow(client, finished)
        interrupted = client.post("/v1/simulate/jobs?max_points=2", json=LONG).headers["location"]
        follow(client, interrupted, until=("running",))
    # The server stopped (lifespan shutdown) in the middle of the long run: it is queued again.
    with sqlite3.connect(tmp_path / "data" / "jobs.sqlite") as db:
        state = db.execute("SELECT state FROM jobs WHERE id = ?", (interrupted.split("/")[-1],)).fetchone()[0]
    assert state == "queued"
    with jobs_client(tmp_path) as client:
        assert client.get(finished).json() == before
        status = follow(client, interrupted)
        assert status["state"] == "done" and status["result"]["scenario"]["duration"] == LONG["duration"]


def test_a_finished_job_survives_a_killed_server(tmp_path):
    env = {"STRIBECK_DATA_DIR": str(tmp_path / "data")}
    with LocalServer(env) as server:
        created = httpx.post(server.url + "/v1/compare/jobs", json={"duration": 4.0, "resolvers": [{"resolver": "qp"}]})
        assert created.status_code == 202, created.text
        location = server.url + created.headers["location"]
        status = follow(httpx, location)
        assert status["state"] == "done"
        server.process.send_signal(signal.SIGKILL)  # no shutdown of any kind
        server.process.wait(30)
    with LocalServer(env) as server:
        again = httpx.get(server.url + created.headers["location"]).json()
    assert again["state"] == "done" and again["result"] == status["result"]
    assert json.dumps(again["result"]) == json.dumps(status["result"])


def test_api_key_guards_every_job_route(tmp_path):
    key = {"X-API-Key": "k3y-for-jobs"}
    with jobs_client(tmp_path, api_key=key["X-API-Key"]) as client:
        for path, body in (("/v1/simulate/jobs", SHORT), ("/v1/compare/jobs", {"resolvers": [{"resolver": "pinv"}]})):
            assert client.post(path, json=body).status_code == 401
            created = client.post(path, json=body, headers=key)
            assert created.status_code == 202, created.text
        location = created.headers["location"]
        for method in ("GET", "DELETE"):
            refused = client.request(method, location)
            assert refused.status_code == 401 and refused.json()["errors"][0]["field"] == "Authorization"
            assert client.request(method, location, headers=key).status_code == 200


@pytest.mark.parametrize("path,model", [("/v1/simulate/jobs", "JobStatus"), ("/v1/compare/jobs", "JobStatus"),
                                        ("/v1/sweeps", "SweepStatus")])
def test_openapi_declares_the_202_and_the_queue_bound(client, path, model):
    operation = client.get("/openapi.json").json()["paths"][path]["post"]
    assert {"202", "422", "429"} <= set(operation["responses"])
    assert operation["responses"]["202"]["content"]["application/json"]["schema"]["$ref"].endswith(f"/{model}")
