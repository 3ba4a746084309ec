"""Client.stream and AsyncClient.stream against a real server: a session, its errors, its refusal."""

import asyncio

import pytest

from stribeck_client import AsyncClient, Client, StribeckError
from tests.client.conftest import API_KEY
from tests.conftest import PAPER_Q0

Q, DQ, TWIST = PAPER_Q0.tolist(), [0.0] * 7, [0.01, -0.005, 0.002, 0.001, 0.0, -0.002]


def test_a_session_steps_in_order_and_reports_an_invalid_step(keyed_server):
    with Client(keyed_server.url, api_key=API_KEY) as client:
        single = client.resolve(resolver="qp", q=Q, dq=DQ, twist=TWIST)
        with client.stream(resolver="qp", control_period=0.1) as stream:
            assert stream.opened.opened.resolver == "qp" and stream.opened.opened.control_period == 0.1
            first = stream.step(Q, DQ, TWIST)
            assert first.k == 0 and first.dq == single.dq  # a session's first step is one independent step
            with pytest.raises(StribeckError) as bad:
                stream.step(Q[:3], DQ, TWIST)
            assert bad.value.status == 422 and bad.value.fields == ["q"]
            answers = stream.steps([{"q": Q, "dq": first.dq, "twist": TWIST}] * 3)
            assert [a.k for a in answers] == [1, 2, 3]


def test_a_bad_opening_and_a_bad_key_raise_with_the_field(keyed_server):
    with Client(keyed_server.url, api_key=API_KEY) as client:
        with pytest.raises(StribeckError) as bad:
            client.stream(resolver="qp", qp={"margin": -1.0})
    assert bad.value.status == 422 and bad.value.fields == ["qp.margin"]
    with Client(keyed_server.url, api_key="wrong") as client:
        with pytest.raises(StribeckError) as refused:
            client.stream(resolver="qp")
    assert refused.value.status == 401 and refused.value.fields == ["Authorization"]


def test_the_async_session_gives_the_same_answers(keyed_server):
    async def run():
        async with AsyncClient(keyed_server.url, api_key=API_KEY) as client:
            async with client.stream(resolver="qp", qp={"sign_policy": "preview"}) as stream:
                return [(await stream.step(Q, DQ, TWIST)).dq for _ in range(5)]

    with Client(keyed_server.url, api_key=API_KEY) as client:
        with client.stream(resolver="qp", qp={"sign_policy": "preview"}) as stream:
            expected = [stream.step(Q, DQ, TWIST).dq for _ in range(5)]
    assert asyncio.run(run()) == expected
