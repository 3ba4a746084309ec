"""The client against a real server (resolve, batch, kinematics, robots, simulate, compare, jobs,
sweeps; sync and async), and its retry and error handling against answers it cannot predict."""

import asyncio
import time

import httpx
import pytest

from schemas.jobs import JobStatus
from schemas.resolve import ResolveRequest
from schemas.simulation import CompareResponse, SimulateResponse
from stribeck_client import AsyncClient, Client, Retry, StribeckError
from tests.client.conftest import API_KEY
from tests.conftest import PAPER_Q0

STATE = {"q": PAPER_Q0.tolist(), "dq": [0.002, -0.001, 0.0015, 0.0005, -0.002, 0.001, 0.0],
         "twist": [0.01, -0.005, 0.002, 0.001, 0.0, -0.002]}
TIMINGS = ("wall_time_s", "solve_time_us")


def without_timings(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k not in TIMINGS}


@pytest.fixture
def client(keyed_server):
    with Client(keyed_server.url, api_key=API_KEY) as client:
        yield client


def test_resolve_meets_the_task_with_the_key_and_a_wire_model(client):
    answer = client.resolve(resolver="qp", **STATE)
    assert answer.status in ("ok", "degraded") and len(answer.dq) == 7
    # J* theta_dot = x_dot with J* from the server's kinematics: the answer does the task
    jacobian = client.kinematics(q=STATE["q"]).generalized_jacobian
    achieved = [sum(row[j] * answer.dq[j] for j in range(7)) for row in jacobian]
    assert achieved == pytest.approx(STATE["twist"], abs=1e-8)
    model = ResolveRequest.model_validate({"resolver": "pinv", **STATE})
    assert client.resolve(model).resolver == "pinv"
    batch = client.resolve_batch([{"resolver": "pinv", **STATE}, model, {"resolver": "gpm", **STATE}])
    assert [r.resolver for r in batch.results] == ["pinv", "pinv", "gpm"]


def test_robots_and_health(client):
    robots = client.robots()
    assert robots.default in [r.name for r in robots.robots]
    assert client.robot(robots.default).dof == 7
    assert client.health()["status"] == "ok"


def test_errors_are_one_type_with_the_problem_details(client, keyed_server):
    with pytest.raises(StribeckError) as bad:
        client.resolve(resolver="pinv", q=[0.0, 0.0], dq=STATE["dq"], twist=STATE["twist"])
    assert bad.value.status == 422 and bad.value.title and str(bad.value).startswith("422 ")
    assert bad.value.fields == ["q"] and "7 entries" in bad.value.errors[0].message
    assert bad.value.instance == "/v1/resolve"
    with pytest.raises(StribeckError) as missing:
        client.robot("no_such_arm")
    assert missing.value.status == 404
    with Client(keyed_server.url) as keyless, pytest.raises(StribeckError) as unauthorized:
        keyless.robots()
    assert unauthorized.value.status == 401 and unauthorized.value.fields == ["Authorization"]
    with Client("http://127.0.0.1:9", timeout=1.0) as nowhere, pytest.raises(StribeckError) as unreachable:
        nowhere.health()  # port 9 (discard) is closed here: no HTTP answer at all
    assert unreachable.value.status is None


def test_simulate_and_compare_synchronous_and_queued_agree(client):
    body = {"resolver": "qp", "duration": 4.0}
    synchronous = client.simulate(body, max_points=20)
    assert isinstance(synchronous, SimulateResponse) and len(synchronous.series.t) <= 21
    job = client.submit_simulate(body, max_points=20)
    assert isinstance(job, JobStatus) and job.kind == "simulate"
    seen = []
    queued = client.wait_job(job, timeout=120, poll=0.1, on_progress=seen.append)
    assert isinstance(queued, SimulateResponse)
    assert without_timings(queued.summary) == without_timings(synchronous.summary)
    assert queued.series.dq == synchronous.series.dq
    assert client.job(job.id).state == "done"

    compare = {"duration": 4.0, "resolvers": [{"resolver": "pinv"}, {"resolver": "qp"}]}
    direct = client.compare(compare)
    via_job = client.wait_job(client.submit_compare(**compare), timeout=120, poll=0.1)
    assert isinstance(via_job, CompareResponse)
    assert [without_timings(r.summary) for r in via_job.results] == [without_timings(r.summary) for r in direct.results]


def test_cancelled_job_raises_with_its_status(client):
    job = client.submit_simulate(resolver="pinv", duration=4000.0, max_points=2)
    cancelled = client.cancel_job(job)
    assert cancelled.state in ("running", "cancelled")
    with pytest.raises(StribeckError) as stopped:
        client.wait_job(job, timeout=120, poll=0.1)
    assert stopped.value.status is None and stopped.value.job.state == "cancelled"


def test_waiting_is_bounded(client):
    job = client.submit_simulate(resolver="pinv", duration=4000.0, max_points=2)
    try:
        started = time.monotonic()
        with pytest.raises(StribeckError) as late:
            client.wait_job(job, timeout=0.3, poll=0.1)
        assert late.value.title == "timeout" and time.monotonic() - started < 10
    finally:
        client.cancel_job(job)


def test_sweep_runs_to_its_statistics(client):
    spec = {"variants": [{"resolver": "pinv"}, {"resolver": "qp"}], "scenario": {"duration": 2.0},
            "random": {"count": 1, "seed": 3, "goal_offset": 0.2}}
    sweep = client.create_sweep(spec)
    done = client.wait_sweep(sweep, timeout=240, poll=0.5)
    assert done.state == "done" and done.runs_done == 2 and done.statistics
    rows = client.sweep_rows(done)
    assert [row.label for row in rows] == ["pinv", "qp"]
    assert client.job(done.id).kind == "sweep"


def test_async_client_does_the_same(keyed_server):
    async def scenario():
        async with AsyncClient(keyed_server.url, api_key=API_KEY) as client:
            answers = await asyncio.gather(*(client.resolve(resolver=r, **STATE) for r in ("pinv", "gpm", "qp")))
            assert [a.resolver for a in answers] == ["pinv", "gpm", "qp"]
            job = await client.submit_compare(duration=4.0, resolvers=[{"resolver": "pinv"}])
            result = await client.wait_job(job, timeout=120, poll=0.1)
            assert isinstance(result, CompareResponse) and result.results[0].label == "pinv"
            with pytest.raises(StribeckError) as bad:
                await client.simulate(resolver="pinv", control_period=0.3)
            assert bad.value.status == 422 and bad.value.fields == ["control_period"]

    asyncio.run(scenario())


def busy_then_ok(busy: int, status: int = 429, retry_after: str | None = "1"):
    """A transport answering ``status`` (with Retry-After) ``busy`` times, then 200; it counts calls."""
    calls = []

    def handler(request):
        calls.append(time.monotonic())
        if len(calls) <= busy:
            headers = {"Retry-After": retry_after} if retry_after is not None else {}
            return httpx.Response(status, headers=headers, json={
                "type": "about:blank", "title": "Too Many Requests", "status": status, "detail": "busy",
                "instance": request.url.path, "errors": [{"field": "", "message": "busy", "type": "too_many_jobs"}]})
        return httpx.Response(200, json={"status": "ok", "modules": {}})

    return handler, calls


def test_retries_honour_retry_after_and_are_bounded():
    handler, calls = busy_then_ok(2)
    with Client("http://stribeck.test", transport=httpx.MockTransport(handler)) as client:
        assert client.health()["status"] == "ok"
    assert len(calls) == 3 and calls[1] - calls[0] >= 0.95 and calls[2] - calls[1] >= 0.95  # waited 1 s each time

    handler, calls = busy_then_ok(10, status=503, retry_after="0")
    with Client("http://stribeck.test", retry=Retry(attempts=3), transport=httpx.MockTransport(handler)) as client:
        with pytest.raises(StribeckError) as refused:
            client.health()
    assert len(calls) == 3 and refused.value.status == 503 and refused.value.retry_after == 0.0

    handler, calls = busy_then_ok(1, retry_after="3600")  # a server asking for an hour waits max_wait
    with Client("http://stribeck.test", retry=Retry(max_wait=0.2), transport=httpx.MockTransport(handler)) as client:
        started = time.monotonic()
        client.health()
    assert len(calls) == 2 and time.monotonic() - started < 5

    handler, calls = busy_then_ok(5)
    with Client("http://stribeck.test", retry=Retry(attempts=1), transport=httpx.MockTransport(handler)) as client:
        with pytest.raises(StribeckError) as once:
            client.health()
    assert len(calls) == 1 and once.value.status == 429 and once.value.retry_after == 1.0


def test_async_retries_too():
    handler, calls = busy_then_ok(1, retry_after=None)  # no Retry-After: the backoff, 0.5 s first

    async def scenario():
        async with AsyncClient("http://stribeck.test", transport=httpx.MockTransport(handler)) as client:
            return await client.health()

    assert asyncio.run(scenario())["status"] == "ok"
    assert len(calls) == 2 and calls[1] - calls[0] >= 0.45
