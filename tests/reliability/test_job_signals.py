"""Signals at every point of a job's life, on a real server: SIGTERM or SIGKILL while jobs are
queued, running, and running with a DELETE the run has not read yet. After a restart on the same
data directory every job ends in a final state (a cancelled one cancelled, at once; the others run
again), and the queue accepts new jobs: no cancelled job holds a place in it.

Before the fix, a DELETE followed within a quarter of a second by SIGTERM put the job back in the
queue with its flag set (the run checked "stopping" before the flag): no driver took it, the bound
counted it, and with two of them a server with max_queued_jobs=2 refused every new job for good. A
DELETE followed by SIGKILL left the job ``running`` for ever.
"""

from __future__ import annotations

import signal
import time

import httpx
import pytest

from tests.reliability.server import LocalServer

#: About 3 s of work on an idle core (100,000 pinv steps in the compiled loop, with their friction
#: and torques): running when the signal comes.
LONG = {"resolver": "pinv", "duration": 1000.0, "control_period": 0.01}
FINAL = ("done", "failed", "cancelled")


def _post(server: LocalServer, body=LONG) -> str:
    created = httpx.post(server.url + "/v1/simulate/jobs?max_points=2", json=body, timeout=30)
    assert created.status_code == 202, created.text
    return created.json()["id"]


def _state(server: LocalServer, job: str) -> str:
    return httpx.get(f"{server.url}/v1/jobs/{job}", timeout=30).json()["state"]


def _wait(server: LocalServer, jobs, states, timeout: float = 120.0) -> dict[str, str]:
    deadline = time.monotonic() + timeout
    while True:
        seen = {job: _state(server, job) for job in jobs}
        if all(state in states for state in seen.values()) or time.monotonic() > deadline:
            return seen
        time.sleep(0.1)


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGKILL], ids=["SIGTERM", "SIGKILL"])
def test_every_job_ends_after_a_signal_and_a_restart(tmp_path, signum):
    env = {"STRIBECK_DATA_DIR": str(tmp_path / "data"), "STRIBECK_MAX_JOBS": "3", "STRIBECK_MAX_QUEUED_JOBS": "2"}
    with LocalServer(env) as server:
        running = [_post(server) for _ in range(3)]
        assert set(_wait(server, running, ("running",), 60).values()) == {"running"}
        waiting = _post(server)
        cancelled_queued = _post(server)
        assert httpx.delete(f"{server.url}/v1/jobs/{cancelled_queued}").json()["state"] == "cancelled"
        deleted = running[:2]
        for job in deleted:  # the runs read the flag within 0.25 s: the signal comes before that
            assert httpx.delete(f"{server.url}/v1/jobs/{job}").status_code == 200
        server.process.send_signal(signum)
        assert server.wait(60) is not None
    with LocalServer(env) as server:
        # The cancelled jobs are cancelled as soon as the server answers (a dead runner is not
        # waited for: no heartbeat grace), the others run again and finish.
        assert _wait(server, deleted, FINAL, 10) == dict.fromkeys(deleted, "cancelled")
        assert _state(server, cancelled_queued) == "cancelled"
        fresh = [_post(server, {"resolver": "pinv", "duration": 10.0}) for _ in range(2)]  # room in the queue
        states = _wait(server, [running[2], waiting, *fresh], FINAL)
        assert states == dict.fromkeys([running[2], waiting, *fresh], "done"), states
        log = server.log()
    assert "Traceback" not in log
