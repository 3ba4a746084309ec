"""Admission in-process (no server): the bound on requests in flight, with an app that holds its
requests until the test lets them go.
"""

from __future__ import annotations

import asyncio

import httpx

from service.admission import AdmissionMiddleware
from service.connections import ConnectionGuard


def test_requests_in_flight_beyond_the_bound_get_503_with_retry_after():
    async def scenario():
        release = asyncio.Event()
        entered = []

        async def app(scope, receive, send):
            entered.append(scope["path"])
            await release.wait()
            await send({"type": "http.response.start", "status": 200, "headers": []})
            await send({"type": "http.response.body", "body": b"ok"})

        refused = []
        guard = ConnectionGuard(5.0, 100, retry_after_seconds=3, count_refused=refused.append)
        admission = AdmissionMiddleware(app, guard, max_body_bytes=1 << 20, max_requests_in_flight=2)
        async with httpx.AsyncClient(transport=httpx.ASGITransport(admission), base_url="http://test") as client:
            held = [asyncio.create_task(client.get(f"/held/{i}")) for i in range(2)]
            while len(entered) < 2:
                await asyncio.sleep(0.01)
            over = await client.get("/over")
            release.set()
            done = await asyncio.gather(*held)
            after = await client.get("/after")
        return over, done, after, refused

    over, done, after, refused = asyncio.run(scenario())
    assert over.status_code == 503 and over.headers["retry-after"] == "3"
    assert over.headers["content-type"] == "application/problem+json"
    assert "2 requests in flight" in over.json()["detail"]
    assert [r.status_code for r in done] == [200, 200] and after.status_code == 200
    assert refused == ["requests"]
