"""The served process's connections: a deadline on receiving each request, a bound on open ones.

Why at the protocol level. uvicorn calls the ASGI app only once a request's headers are parsed,
and its one time limit, the keep-alive idle timeout, is disarmed by the first byte that arrives:
a client that sends half a request line, half its headers or nothing at all holds its socket for
ever, and no middleware ever hears of it. So the part of the deadline before the app is called,
and the connection count, live in the HTTP protocol, through uvicorn's documented extension point
for it: ``Config(http=...)`` takes a protocol class or its import string
(``stribeck serve`` passes ``service.connections:GuardedHttpProtocol``). The class is the protocol
uvicorn's ``--http auto`` picks (httptools when installed, else h11) with three
:class:`asyncio.Protocol` methods extended and nothing else of uvicorn's touched:

* ``connection_made``: count the connection, arm its deadline; above the hard bound, close it at
  once (the descriptor is what must not run out);
* ``data_received``: the first byte of a request on an idle keep-alive connection arms a new
  deadline; the bytes of a request's line and headers are counted as they arrive, before the
  parser sees them (below);
* ``connection_lost``: uncount it, disarm.

A request that is not complete ``request_timeout`` seconds after its first byte (or after the
connection opened) is answered ``408`` (problem details, ``Connection: close``) and its connection
closed. Before the app is called this module writes that answer; afterwards the app answers it
(:mod:`service.admission`, which waits on the body with the rest of the same deadline).

The app finds its connection through the context variable :data:`CURRENT_CONNECTION`: uvicorn
starts each request's task from inside ``data_received``, and asyncio copies the caller's context
into every new task. (uvicorn's opt-in ``reset_contextvars`` hides it; ``stribeck serve`` leaves
it off. Without a connection, as under a test client or another server, the app counts the
deadline from its own start and sees no connection bound.)

A request whose request line and headers, counted from the request's first byte up to and with
the blank line that ends them, are more than ``max_header_bytes`` (64 KiB by default), or that has
more than ``max_header_count`` header fields, is answered ``431`` (problem details naming
``headers``, ``Connection: close``) as soon as the byte or the line over the limit arrives, and
its connection closed: the parser never holds more than the limit, and no application code runs.
Bytes are fed to the parser in pieces that stop at the end of the headers, so a body is never
counted; a request pipelined behind another one's body in the same read is counted from the
connection's next read on (at most one read, 256 KiB, more).

Connections above ``max_connections`` are answered ``503`` + ``Retry-After`` on their first request
(by :mod:`service.admission`, so the answer is the usual problem details) and closed; above the
hard bound (``max_connections`` + a quarter) they are closed at once, unanswered. uvicorn's own
``limit_concurrency`` is not used: its 503 is plain text without ``Retry-After``, it counts
connections and running requests against one number, and it counts nothing in /metrics.

A WebSocket upgrade (``/v1/stream``) keeps its connection counted: the HTTP protocol hands it to
:class:`GuardedWebSocketProtocol` (``stribeck serve`` passes it as ``Config(ws=...)``), which
uncounts it when the session's connection closes.

All of this is per worker process: each has its own connections, descriptors and event loop.
"""

from __future__ import annotations

import asyncio
import logging
import re
import resource
from contextvars import ContextVar
from http import HTTPStatus

import h11
from uvicorn.protocols.http.h11_impl import H11Protocol
from uvicorn.protocols.websockets.auto import AutoWebSocketsProtocol

from .problems import problem_response

log = logging.getLogger("stribeck.service")

#: The connection of the request being handled, set by :class:`GuardedHttpProtocol` while uvicorn
#: starts the request's task (which keeps a copy of it).
CURRENT_CONNECTION: ContextVar["GuardedConnection | None"] = ContextVar("stribeck_connection", default=None)

#: The end of a request's headers: an empty line (parsers accept a bare LF as a line end too).
_BLANK_LINE = re.compile(rb"\r?\n\r?\n")

#: How long a WebSocket session has, after the server's shutdown began, to close itself (1001).
SHUTDOWN_GRACE_SECONDS = 5.0

#: Descriptors kept for everything else a worker opens (models, logs, metrics files, job store).
RESERVED_DESCRIPTORS = 256


def hard_connection_bound(max_connections: int) -> int:
    """Connections above this are closed unanswered: the 503 answers get a quarter more room."""
    return max_connections + max(16, max_connections // 4)


def fit_descriptor_limit(max_connections: int) -> int:
    """The connection bound this process can hold: raise the soft descriptor limit to what the hard
    bound needs (up to the hard limit), and lower the bound if even that is not enough."""
    needed = hard_connection_bound(max_connections) + RESERVED_DESCRIPTORS
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    if soft != resource.RLIM_INFINITY and soft < needed:
        target = needed if hard == resource.RLIM_INFINITY else min(needed, hard)
        try:
            resource.setrlimit(resource.RLIMIT_NOFILE, (target, hard))
            soft = target
        except (ValueError, OSError):
            pass
    if soft == resource.RLIM_INFINITY or soft >= needed:
        return max_connections
    fitted = max(1, (soft - RESERVED_DESCRIPTORS) * 4 // 5)
    log.warning("open-file limit %d: serving at most %d connections (not %d)", soft, fitted, max_connections)
    return fitted


class ConnectionGuard:
    """Per process: the deadline, the connection bounds, and the counts of what was shed.

    ``timeouts(phase)`` and ``refused(reason)`` are callables counting one event (the metrics'
    counters); this module knows nothing of Prometheus.
    """

    #: The guard of the app being served in this process (set by :func:`service.app.create_app`).
    active: "ConnectionGuard | None" = None

    def __init__(self, request_timeout: float, max_connections: int, retry_after_seconds: int,
                 count_timeout=lambda phase: None, count_refused=lambda reason: None,
                 max_header_bytes: int = 65536, max_header_count: int = 100) -> None:
        self.request_timeout = request_timeout
        self.max_header_bytes = max_header_bytes
        self.max_header_count = max_header_count
        self.max_connections = max_connections
        self.hard_bound = hard_connection_bound(max_connections)
        self.retry_after_seconds = retry_after_seconds
        self.count_timeout = count_timeout
        self.count_refused = count_refused
        self.open_connections = 0
        # Written to a connection whose request headers did not arrive in time (no app involved).
        self.timeout_bytes = _raw(timeout_problem(request_timeout, "request", instance=None))
        # ... or whose headers are over a limit.
        self.too_large_bytes = _raw(_headers_problem(f"request line and headers over the limit of {max_header_bytes} "
                                                     "bytes (max_header_bytes)"))
        self.too_many_bytes = _raw(_headers_problem(f"more than {max_header_count} header fields (max_header_count)"))


def _raw(response) -> bytes:
    """A whole HTTP/1.1 response as bytes, for the protocol to write where no app runs."""
    status = HTTPStatus(response.status_code)
    head = [f"HTTP/1.1 {status.value} {status.phrase}\r\n".encode("ascii")]
    head += [name + b": " + value + b"\r\n" for name, value in response.raw_headers]
    return b"".join(head) + b"\r\n" + response.body


def _headers_problem(message: str):
    return problem_response(431, f"headers: {message}", None,
                            [{"field": "headers", "message": message, "type": "headers_too_large"}],
                            headers={"Connection": "close"})


def timeout_problem(request_timeout: float, field: str, instance: str | None):
    message = f"not received completely within {request_timeout:g} s"
    return problem_response(408, f"{field}: {message}", instance,
                            [{"field": field, "message": message, "type": "request_timeout"}],
                            headers={"Connection": "close"})


class GuardedConnection:
    """One TCP connection's deadline: armed from a request's first byte until its app call takes over.

    States: *receiving* (``deadline`` set, the timer armed until the app starts), *in the app*
    (``request`` set; the app enforces ``deadline`` on the body, then clears it), *idle*.
    """

    __slots__ = ("guard", "transport", "loop", "deadline", "timer", "request", "early_data", "over_bound",
                 "header_bytes", "header_lines", "header_tail", "on_shutdown")

    def __init__(self, guard: ConnectionGuard, transport: asyncio.Transport, loop: asyncio.AbstractEventLoop) -> None:
        self.guard = guard
        self.transport = transport
        self.loop = loop
        self.deadline: float | None = None
        self.timer: asyncio.TimerHandle | None = None
        self.request: object | None = None  # the token of the request in the app
        self.early_data = False  # bytes of a next request arrived while one was in the app
        self.over_bound = False  # answered 503 on its first request
        self.header_bytes = 0  # of the request line and headers being received
        self.header_lines = 0  # line ends among them
        self.header_tail = b""  # their last 3 bytes: a blank line may span two reads
        self.on_shutdown = None  # a WebSocket session's callback when the server shuts down

    # --- protocol side ---
    def begin_request(self) -> None:
        self.deadline = self.loop.time() + self.guard.request_timeout
        self._arm()

    def data_arrived(self) -> None:
        if self.request is None:
            if self.deadline is None:
                self.begin_request()
        elif self.deadline is None:
            self.early_data = True

    def closed(self) -> None:
        self._disarm()
        self.deadline = None

    def _arm(self) -> None:
        self._disarm()
        if self.deadline is not None:
            self.timer = self.loop.call_at(self.deadline, self._expired)

    def _disarm(self) -> None:
        if self.timer is not None:
            self.timer.cancel()
            self.timer = None

    def _expired(self) -> None:
        self.timer = None
        if self.request is not None or self.transport.is_closing():
            return  # the app has this request and answers the timeout itself
        self.guard.count_timeout("headers")
        self.transport.write(self.guard.timeout_bytes)
        self.transport.close()

    def header_part(self, data: bytes) -> tuple[int, bytes | None]:
        """Count the leading bytes of ``data`` that belong to the request line and headers being
        received (all of it, or up to the blank line that ends them, after which the budget starts
        again for the next request): returns their number, and the 431 answer to write instead when
        they go past a limit."""
        guard = self.guard
        room = guard.max_header_bytes - self.header_bytes
        window = self.header_tail + data[:room]
        end = _BLANK_LINE.search(window)
        size = end.end() - len(self.header_tail) if end else min(len(data), room)
        self.header_lines += data[:size].count(b"\n")
        fields = self.header_lines - (2 if end else 1)  # the request line and the blank line are not fields
        if fields > guard.max_header_count:
            return size, guard.too_many_bytes
        if end is None and len(data) > room:
            return size, guard.too_large_bytes
        if end is None:
            self.header_bytes += size
            self.header_tail = window[-3:]
        else:
            self.header_bytes = self.header_lines = 0
            self.header_tail = b""
        return size, None

    # --- app side (service.admission) ---
    def app_started(self, token: object) -> float:
        """A request reached the app: returns its deadline (loop time) for receiving the body."""
        self._disarm()
        self.request = token
        if self.deadline is None:
            self.deadline = self.loop.time() + self.guard.request_timeout
        return self.deadline

    def body_received(self, token: object) -> None:
        if self.request is token:
            self.deadline = None

    def app_finished(self, token: object) -> None:
        """The response is complete (or the app gave up): the connection may carry the next request."""
        if self.request is not token:
            return
        self.request = None
        if self.deadline is not None:  # answered before its body arrived: the rest keeps the deadline
            self._arm()
        elif self.early_data:
            self.early_data = False
            self.begin_request()


class _CountedConnection:
    """What both guarded protocols do with their :class:`GuardedConnection`: make it the app's
    (:data:`CURRENT_CONNECTION`, seen by the tasks uvicorn starts from ``data_received``), and
    uncount it when the connection is lost."""

    stribeck_connection: GuardedConnection | None = None

    def data_received(self, data: bytes) -> None:
        token = CURRENT_CONNECTION.set(self.stribeck_connection)
        try:
            super().data_received(data)
        finally:
            CURRENT_CONNECTION.reset(token)

    def connection_lost(self, exc: Exception | None) -> None:
        connection = self.stribeck_connection
        if connection is not None:
            self.stribeck_connection = None
            connection.closed()
            connection.guard.open_connections -= 1
        super().connection_lost(exc)


class _Guarded(_CountedConnection):
    """What both of uvicorn's HTTP protocols get: :class:`GuardedConnection` deadlines, the
    connection bounds and the header limits. Mixed in before the protocol class."""

    def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
        super().connection_made(transport)
        guard = ConnectionGuard.active
        if guard is None:
            return
        connection = self.stribeck_connection = GuardedConnection(guard, transport, asyncio.get_running_loop())
        guard.open_connections += 1
        if guard.open_connections > guard.hard_bound:
            guard.count_refused("connections")
            transport.abort()
            return
        connection.over_bound = guard.open_connections > guard.max_connections
        connection.begin_request()

    def data_received(self, data: bytes) -> None:
        connection = self.stribeck_connection
        if connection is None:
            super().data_received(data)
            return
        connection.data_arrived()
        self._feed(connection, data)

    def _feed(self, connection: GuardedConnection, data: bytes) -> None:
        """Hand ``data`` to uvicorn's parser, header bytes counted first and cut where the headers end."""
        while data:
            if self._receiving_body():
                super().data_received(data)
                return
            size, refusal = connection.header_part(data)
            if refusal is not None:
                connection.transport.write(refusal)
                connection.transport.close()
                return
            super().data_received(data[:size])
            data = data[size:]
            if connection.transport.is_closing():
                return
            if self.stribeck_connection is not connection:  # upgraded: the rest is the WebSocket's
                if data:
                    connection.transport.get_protocol().data_received(data)
                return

    def _receiving_body(self) -> bool:
        raise NotImplementedError

    def handle_websocket_upgrade(self, *event) -> None:
        """Hand the connection, still counted, to the WebSocket protocol uvicorn switches to (this
        protocol never hears of it again); its header deadline ends here: the upgrade is in."""
        connection = self.stribeck_connection
        self.stribeck_connection = None
        if connection is not None:
            connection.closed()
        GuardedWebSocketProtocol.adopted = connection
        try:
            super().handle_websocket_upgrade(*event)
        finally:
            GuardedWebSocketProtocol.adopted = None


class GuardedH11Protocol(_Guarded, H11Protocol):
    """uvicorn's h11 protocol, guarded."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        guard = ConnectionGuard.active
        if guard is not None:
            # h11's own bound on what it buffers (16 KiB by default, a 400) gives way to ours.
            self.conn = h11.Connection(h11.SERVER, max_incomplete_event_size=guard.max_header_bytes + 256 * 1024)

    def _receiving_body(self) -> bool:
        return self.conn.their_state is h11.SEND_BODY


try:
    from uvicorn.protocols.http.httptools_impl import HttpToolsProtocol
except ImportError:  # no httptools: uvicorn's own choice (--http auto) is h11 too
    GuardedHttpProtocol: type = GuardedH11Protocol
else:
    class GuardedHttpToolsProtocol(_Guarded, HttpToolsProtocol):
        """uvicorn's httptools protocol, guarded; the parser's callbacks say where a body is."""

        _in_body = False

        def on_headers_complete(self) -> None:
            self._in_body = True
            super().on_headers_complete()

        def on_message_complete(self) -> None:
            self._in_body = False
            super().on_message_complete()

        def _receiving_body(self) -> bool:
            return self._in_body

    GuardedHttpProtocol = GuardedHttpToolsProtocol


class GuardedWebSocketProtocol(_CountedConnection, AutoWebSocketsProtocol):
    """uvicorn's WebSocket protocol for a connection upgraded by :class:`GuardedHttpProtocol`: the
    connection stays counted until it closes, and a server shutdown lets the session close itself.

    uvicorn's shutdown closes every WebSocket at once with code 1012. A session that asked to hear
    of the shutdown (``GuardedConnection.on_shutdown``, set by :mod:`service.streams`) is told
    instead, answers the step in flight and closes with 1001; uvicorn's close follows after
    :data:`SHUTDOWN_GRACE_SECONDS` if it has not.
    """

    #: The connection of the upgrade being handed over (set around uvicorn's synchronous switch).
    adopted: GuardedConnection | None = None

    def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
        self.stribeck_connection = GuardedWebSocketProtocol.adopted
        super().connection_made(transport)

    def shutdown(self) -> None:
        connection = self.stribeck_connection
        notify = connection.on_shutdown if connection is not None else None
        if notify is None:
            super().shutdown()
            return
        connection.on_shutdown = None
        notify()
        asyncio.get_running_loop().call_later(SHUTDOWN_GRACE_SECONDS, super().shutdown)
