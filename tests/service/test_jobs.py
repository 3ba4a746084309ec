"""The bounded job pool: a full pool refuses at once (429 + Retry-After), long runs stop on their
deadline (503), and the HTTP layer shows the same on a live server."""

import concurrent.futures
import threading
import time

import anyio
import httpx
import pytest

from service.jobs import JobPool
from service.metrics import ServiceMetrics
from service.problems import ServiceError
from tests.service.conftest import LiveServer

LONG_RUN = {"resolver": "pinv", "duration": 4000.0}  # 40000 control steps: ~3 s here, the most the scenario allows


def test_full_pool_refuses_immediately_and_frees_its_slot():
    async def scenario():
        pool = JobPool(1, 7, 30.0, ServiceMetrics())
        gate = threading.Event()
        async with anyio.create_task_group() as tasks:
            tasks.start_soon(pool.run, "simulate", lambda should_stop: gate.wait(10))
            await anyio.sleep(0.05)
            assert pool.running == 1
            started = time.monotonic()
            with pytest.raises(ServiceError) as refused:
                await pool.run("simulate", lambda should_stop: "never")
            assert time.monotonic() - started < 0.5  # refused, not queued behind the 10 s job (loaded CI has slack)
            assert refused.value.status == 429 and refused.value.headers["Retry-After"] == "7"
            gate.set()
        assert pool.running == 0
        assert await pool.run("simulate", lambda should_stop: "ran") == "ran"

    anyio.run(scenario)


def test_deadline_stops_a_job_with_503():
    async def scenario():
        pool = JobPool(2, 1, 0.1, ServiceMetrics())

        def job(should_stop):
            while not should_stop():
                time.sleep(0.01)
            raise RuntimeError("stopped")  # whatever the job raises once stopped

        with pytest.raises(ServiceError) as stopped:
            await pool.run("simulate", job)
        assert stopped.value.status == 503 and stopped.value.code == "job_timeout"

    anyio.run(scenario)


def test_module_doc_quotes_the_default_switch_interval():
    # The module's docstring quotes the switch interval the server sets, not Python's default (5 ms).
    import service.jobs
    from service.settings import Settings

    assert f"{Settings().switch_interval_seconds * 1e3:g} ms" in service.jobs.__doc__


def test_shutdown_refuses_new_jobs():
    async def scenario():
        pool = JobPool(2, 1, 10.0, ServiceMetrics())
        pool.shutting_down.set()
        with pytest.raises(ServiceError) as refused:
            await pool.run("batch", lambda should_stop: None)
        assert refused.value.status == 503

    anyio.run(scenario)


@pytest.fixture(scope="module")
def one_slot_server():
    server = LiveServer(env={"STRIBECK_MAX_JOBS": "1", "STRIBECK_JOB_TIMEOUT_SECONDS": "60"})
    yield server
    server.stop()


def test_live_second_simulation_gets_429_while_resolve_still_answers(one_slot_server):
    url = one_slot_server.url
    with concurrent.futures.ThreadPoolExecutor(2) as executor:
        first = executor.submit(httpx.post, url + "/v1/simulate?max_points=2", json=LONG_RUN, timeout=60)
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:  # wait until the first run holds the slot
            if 'stribeck_jobs_running 1.0' in httpx.get(url + "/metrics").text:
                break
            time.sleep(0.05)
        second = httpx.post(url + "/v1/simulate?max_points=2", json=LONG_RUN, timeout=60)
        assert second.status_code == 429, second.text
        assert second.headers["retry-after"] == "1"
        assert second.headers["content-type"] == "application/problem+json"
        # The event loop is free: a resolve is answered while the simulation still runs (checked
        # against the run itself, not a wall-clock bound, which a loaded machine can miss).
        body = {"resolver": "gpm", "q": [0.3] * 7, "dq": [0.01] * 7, "twist": [0.01, 0, 0, 0, 0, 0]}
        assert httpx.post(url + "/v1/resolve", json=body).status_code == 200
        assert 'stribeck_jobs_running 1.0' in httpx.get(url + "/metrics").text and not first.done()
        assert first.result().status_code == 200


def test_live_job_time_limit_is_a_503():
    server = LiveServer(env={"STRIBECK_JOB_TIMEOUT_SECONDS": "0.05"})
    try:
        response = httpx.post(server.url + "/v1/simulate", json=LONG_RUN, timeout=60)
        assert response.status_code == 503
        assert "time limit" in response.json()["detail"]
        assert response.headers["retry-after"]
    finally:
        server.stop()
