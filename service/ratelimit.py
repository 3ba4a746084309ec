"""Fair share per API key: a token bucket per key on /v1, answering ``429`` + ``Retry-After``.

Each key's bucket holds at most ``burst`` tokens and refills at ``rate`` tokens per second; a
request takes one token. With tokens b at time t0, at time t the bucket holds

    b(t) = min(burst, b(t0) + rate (t - t0)),

so a client may send ``burst`` requests at once and ``rate`` per second on average. A request that
finds fewer than one token is refused with ``Retry-After = ceil((1 - b) / rate)`` seconds (at
least 1), the time until the next token; refused requests take nothing, so a client that backs
off as told is served next time.

Which key a request carries is set by :class:`service.security.ApiKeyMiddleware` (the position of
the matching configured key, in ``scope["state"]``), so only authenticated requests reach a
bucket and there are as many buckets as configured keys. State lives in memory, per worker
process: with N workers a key may get up to N times the rate, and a restart refills every bucket.
"""

from __future__ import annotations

import math
import time

from starlette.types import ASGIApp, Receive, Scope, Send

from .problems import problem_body, send_problem
from .security import API_KEY_STATE


class TokenBucket:
    __slots__ = ("rate", "burst", "tokens", "stamp")

    def __init__(self, rate: float, burst: int, now: float) -> None:
        self.rate = rate
        self.burst = float(burst)
        self.tokens = float(burst)
        self.stamp = now

    def take(self, now: float, count: int = 1) -> float:
        """Take ``count`` tokens: 0.0 when there were that many, else the seconds until there are
        (nothing is taken then)."""
        self.tokens = min(self.burst, self.tokens + self.rate * (now - self.stamp))
        self.stamp = now
        if self.tokens >= count:
            self.tokens -= count
            return 0.0
        return (count - self.tokens) / self.rate


class RateLimiter:
    """One :class:`TokenBucket` per API key (its position among the configured keys), shared by
    the HTTP middleware and the streaming sessions (a stream's step counts as one request)."""

    def __init__(self, rate: float, burst: int, count_limited=lambda: None, clock=time.monotonic) -> None:
        self.rate = rate
        self.burst = burst
        self.count_limited = count_limited
        self.clock = clock
        self.buckets: dict[int, TokenBucket] = {}

    def refusal(self, key: int | None, instance: str | None, count: int = 1) -> tuple[dict, dict] | None:
        """None when ``key`` (None: no key, not limited) may make ``count`` more requests now; else
        the 429 problem body and its headers (``Retry-After``)."""
        if key is None:
            return None
        now = self.clock()
        bucket = self.buckets.get(key)
        if bucket is None:
            bucket = self.buckets[key] = TokenBucket(self.rate, self.burst, now)
        wait = bucket.take(now, count)
        if wait == 0.0:
            return None
        self.count_limited()
        retry_after = max(1, math.ceil(wait))
        message = f"rate limit of this API key exceeded ({self.rate:g} requests/s, burst {self.burst}); retry in {retry_after} s"
        problem = problem_body(429, f"Authorization: {message}", instance,
                               [{"field": "Authorization", "message": message, "type": "rate_limited"}])
        return problem, {"Retry-After": str(retry_after)}


class RateLimitMiddleware:
    """Pure ASGI middleware, just inside the API key check; requests without a key pass untouched.
    A WebSocket upgrade counts as one request."""

    def __init__(self, app: ASGIApp, limiter: RateLimiter) -> None:
        self.app = app
        self.limiter = limiter

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        key = scope.get("state", {}).get(API_KEY_STATE) if scope["type"] in ("http", "websocket") else None
        refused = self.limiter.refusal(key, scope.get("path"))
        if refused is None:
            await self.app(scope, receive, send)
            return
        problem, headers = refused
        await send_problem(scope, receive, send, problem, headers)
