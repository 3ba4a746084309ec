"""Fair share per API key: a client over its rate gets 429 with Retry-After, another key is unaffected.

On a real server with two keys, 2 requests/s and a burst of 3; plus the token bucket's arithmetic
against its formula, b(t) = min(burst, b(t0) + rate (t - t0)), on a clock the test sets.
"""

from __future__ import annotations

import json
import time

import pytest

from service.ratelimit import TokenBucket
from tests.reliability.raw_http import KeepAliveClient
from tests.reliability.server import LocalServer
from tests.service.conftest import resolve_body

KEY_A, KEY_B = "ground-station-a-0123456789", "ground-station-b-9876543210"
RATE, BURST = 2.0, 3
SETTINGS = {"STRIBECK_API_KEYS": f"{KEY_A},{KEY_B}", "STRIBECK_RATE_LIMIT_PER_SECOND": str(RATE),
            "STRIBECK_RATE_LIMIT_BURST": str(BURST)}


def test_a_client_over_its_rate_gets_429_and_another_key_is_unaffected():
    with LocalServer(SETTINGS) as server:
        client = KeepAliveClient(server.port)
        a = {"Authorization": f"Bearer {KEY_A}"}
        b = {"X-API-Key": KEY_B}
        t0 = time.monotonic()
        statuses = [client.request("POST", "/v1/resolve", resolve_body(), a)[0] for _ in range(BURST)]
        status, headers, body = client.request("POST", "/v1/resolve", resolve_body(), a)
        elapsed = time.monotonic() - t0
        assert statuses == [200] * BURST
        assert elapsed < 1 / RATE  # the test itself was fast enough to exceed the rate
        assert status == 429, body
        assert headers["content-type"] == "application/problem+json"
        assert int(headers["retry-after"]) >= 1
        problem = json.loads(body)
        assert problem["errors"][0]["field"] == "Authorization" and KEY_A not in body.decode()

        # The other key has its own bucket: its full burst is served.
        assert [client.request("POST", "/v1/resolve", resolve_body(), b)[0] for _ in range(BURST)] == [200] * BURST
        # Back off as told and the first key is served again.
        time.sleep(int(headers["retry-after"]))
        assert client.request("POST", "/v1/resolve", resolve_body(), a)[0] == 200
        # Health and metrics are not /v1: no key, no bucket.
        assert client.request("GET", "/healthz")[0] == 200
        _, _, metrics = client.request("GET", "/metrics")
        client.close()
    limited = next(float(line.split()[-1]) for line in metrics.decode().splitlines()
                   if line.startswith("stribeck_rate_limited_total "))
    assert limited == 1


def test_token_bucket_follows_its_formula():
    bucket = TokenBucket(rate=4.0, burst=2, now=0.0)
    assert [bucket.take(0.0), bucket.take(0.0)] == [0.0, 0.0]  # the full burst at once
    assert bucket.take(0.0) == pytest.approx(0.25)  # one token takes 1 / rate
    assert bucket.take(0.1) == pytest.approx(0.15)  # 0.4 of a token refilled, a refusal takes none
    assert bucket.take(0.25) == 0.0
    assert bucket.take(10.0) == 0.0 and bucket.take(10.0) == 0.0  # refill stops at the burst
    assert bucket.take(10.0) == pytest.approx(0.25)
