"""Admission: what a request must satisfy before the app sees it, as one pure ASGI middleware.

For every HTTP request, in this order:

1. its connection (:mod:`service.connections`) hands over the request's deadline: the instant,
   ``request_timeout`` after the request's first byte, by which the whole request must be in;
2. a connection opened above ``max_connections`` is answered ``503`` + ``Retry-After`` +
   ``Connection: close`` (counted in ``stribeck_connections_refused_total``, reason
   ``connections``);
3. a declared ``Content-Length`` above ``max_body_bytes`` is answered ``413`` before any byte of
   the body is read;
4. the body is read here, whole, waiting at most until the deadline: past it the request is
   answered ``408`` (problem details naming ``body``, ``Connection: close``; counted in
   ``stribeck_request_timeouts_total``, phase ``body``); past ``max_body_bytes`` (a chunked body),
   ``413``;
5. with ``max_requests_in_flight`` requests already in the app, ``503`` + ``Retry-After`` (reason
   ``requests``);
6. the app gets the body as one ``http.request`` message.

Reading the body before the app is what keeps a slow upload cheap: it costs the server a buffer
and a timer, never a route, a dependency or an exception handler, and it never counts as in
flight, so a crowd of slow uploads cannot lock a well-behaved client out. (The service parses
every body whole anyway, :mod:`service.body`; the buffer is bounded by ``max_body_bytes``.)

Without a guarded connection (a test client, another server) the deadline counts from the app's
start and there is no connection bound. Counts are per worker process.
"""

from __future__ import annotations

import asyncio

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from .connections import CURRENT_CONNECTION, ConnectionGuard, timeout_problem
from .problems import busy_problem, problem_response, send_problem


class BodyTooLarge(Exception):
    pass


def _declared_length(scope: Scope) -> int | None:
    """The body's declared length: None for no body, -1 for a chunked one (or an unreadable length)."""
    for name, value in scope["headers"]:
        if name == b"content-length":
            try:
                return int(value) or None
            except ValueError:
                return -1
        if name == b"transfer-encoding":
            return -1
    return None


class AdmissionMiddleware:
    def __init__(self, app: ASGIApp, guard: ConnectionGuard, max_body_bytes: int, max_requests_in_flight: int) -> None:
        self.app = app
        self.guard = guard
        self.max_body_bytes = max_body_bytes
        self.max_requests_in_flight = max_requests_in_flight
        self.in_flight = 0

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] == "websocket":
            await self._upgrade(scope, receive, send)
            return
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        guard = self.guard
        connection = CURRENT_CONNECTION.get()
        if connection is not None:
            deadline = connection.app_started(scope)
        else:
            deadline = asyncio.get_running_loop().time() + guard.request_timeout
        try:
            if connection is not None and connection.over_bound:
                await self._refuse(scope, receive, send, "connections",
                                   f"more than {guard.max_connections} connections open", close=True)
                return
            app_receive = receive
            declared = _declared_length(scope)
            if declared is not None:
                try:
                    if declared > self.max_body_bytes:
                        raise BodyTooLarge
                    async with asyncio.timeout_at(deadline):
                        app_receive = await _received_body(receive, self.max_body_bytes)
                except TimeoutError:
                    guard.count_timeout("body")
                    await timeout_problem(guard.request_timeout, "body", scope.get("path"))(scope, receive, send)
                    return
                except BodyTooLarge:
                    await self._too_large(scope, receive, send)
                    return
            if connection is not None:
                connection.body_received(scope)
            if self.in_flight >= self.max_requests_in_flight:
                await self._refuse(scope, receive, send, "requests",
                                   f"{self.max_requests_in_flight} requests in flight", close=False)
                return
            self.in_flight += 1
            try:
                await self.app(scope, app_receive, send)
            finally:
                self.in_flight -= 1
        finally:
            if connection is not None:
                connection.app_finished(scope)

    async def _upgrade(self, scope: Scope, receive: Receive, send: Send) -> None:
        """A WebSocket upgrade: its connection counts against the bound like any other (an
        upgrade above it is refused with 503); a session is not a request in flight (it lasts as
        long as the client keeps it; :mod:`service.streams` bounds the sessions)."""
        connection = CURRENT_CONNECTION.get()
        if connection is not None and connection.over_bound:
            await self._refuse(scope, receive, send, "connections",
                               f"more than {self.guard.max_connections} connections open", close=True)
            return
        await self.app(scope, receive, send)

    async def _refuse(self, scope: Scope, receive: Receive, send: Send, reason: str, detail: str, close: bool) -> None:
        self.guard.count_refused(reason)
        await send_problem(scope, receive, send, *busy_problem(reason, detail, scope.get("path"),
                                                               self.guard.retry_after_seconds, close))


    async def _too_large(self, scope: Scope, receive: Receive, send: Send) -> None:
        message = f"exceeds the limit of {self.max_body_bytes} bytes"
        # Connection: close, since the rest of a body the server will not read is not worth receiving.
        response = problem_response(413, f"body: request body {message}", scope.get("path"),
                                    [{"field": "body", "message": message, "type": "body_too_large"}],
                                    headers={"Connection": "close"})
        await response(scope, receive, send)


async def _received_body(receive: Receive, limit: int) -> Receive:
    """Read the whole body (BodyTooLarge past ``limit`` bytes); return a ``receive`` that hands it
    over as one message, then delegates (the app may wait for a disconnect)."""
    chunks = []
    size = 0
    while True:
        message = await receive()
        if message["type"] != "http.request":  # the client left: the app hears it as it would have
            first = message
            break
        chunks.append(message.get("body", b""))
        size += len(chunks[-1])
        if size > limit:
            raise BodyTooLarge
        if not message.get("more_body", False):
            first = {"type": "http.request", "body": chunks[0] if len(chunks) == 1 else b"".join(chunks),
                     "more_body": False}
            break
    pending = [first]

    async def replay() -> Message:
        return pending.pop() if pending else await receive()

    return replay
