"""Request headers are bounded in the HTTP layer: past STRIBECK_MAX_HEADER_BYTES (request line and
headers, counted as they arrive) or STRIBECK_MAX_HEADER_COUNT fields, 431 problem details and a
closed connection, before any application code runs; bodies, pipelined requests and headers
within the limits are served as before. Both of uvicorn's HTTP protocols: httptools (what
``stribeck serve`` runs) on a real server, h11 in-process.

Before the limits, a 70 KiB header was served and a streamed 60 MiB one was read until the
request deadline (408 after 10 s).
"""

from __future__ import annotations

import json
import socket
import threading
import time

import pytest
import uvicorn

from service import connections
from service.app import create_app
from service.settings import Settings
from tests.reliability.server import HOST, LocalServer, free_port

LIMIT = 4096


def _request(fields: int = 1, pad: int = 0, end: bytes = b"Connection: close\r\n\r\n") -> bytes:
    """A GET /healthz whose request line and headers are ``pad`` bytes longer than the least."""
    head = b"GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\n" + b"".join(b"X-%d: 1\r\n" % i for i in range(fields - 2))
    return head + (b"X-Pad: " + b"p" * (pad - 9) + b"\r\n" if pad else b"") + end


def _sized(total: int) -> bytes:
    """A GET /healthz whose request line and headers are ``total`` bytes exactly, with 3 fields."""
    least = len(_request(2)) + 9
    request = _request(2, pad=total - least + 9)
    assert len(request) == total
    return request


def _exchange(port: int, data: bytes, chunk: int | None = None) -> tuple[bytes, int]:
    """Send ``data`` (in ``chunk``-byte writes while the server reads), return what came back and
    how many bytes were sent before the server closed."""
    sock = socket.create_connection((HOST, port), timeout=10)
    sent = 0
    try:
        for start in range(0, len(data), chunk or len(data)):
            sock.sendall(data[start:start + (chunk or len(data))])
            sent = start + (chunk or len(data))
    except (BrokenPipeError, ConnectionResetError):
        pass
    received = b""
    try:
        while chunk_in := sock.recv(65536):
            received += chunk_in
    except ConnectionResetError:
        pass
    sock.close()
    return received, sent


def _status(response: bytes) -> int:
    return int(response.split(b" ", 2)[1])


def _problem(response: bytes) -> dict:
    head, _, body = response.partition(b"\r\n\r\n")
    assert b"content-type: application/problem+json" in head.lower() and b"connection: close" in head.lower()
    return json.loads(body)


def _check_limits(port: int, limit: int) -> None:
    assert _status(_exchange(port, _sized(limit))[0]) == 200
    over, _ = _exchange(port, _sized(limit + 1))
    assert _status(over) == 431 and _problem(over)["errors"][0]["field"] == "headers"
    assert f"{limit} bytes" in _problem(over)["detail"]
    # Counted as they arrive: a byte at a time, the same bound.
    assert _status(_exchange(port, _sized(limit + 1), chunk=1)[0]) == 431
    assert _status(_exchange(port, _request(100))[0]) == 200
    many, _ = _exchange(port, _request(101))
    assert _status(many) == 431 and "101" not in _problem(many)["detail"] and "100 header fields" in _problem(many)["detail"]
    # A body is not a header: 900 KiB in the same write as the headers is served.
    body = json.dumps({"q": [0.1] * 7}).encode() + b" " * (900 << 10)
    post = (b"POST /v1/kinematics HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\nConnection: close\r\n"
            b"Content-Length: %d\r\n\r\n" % len(body)) + body
    assert _status(_exchange(port, post)[0]) == 200
    # Pipelined requests each get their own budget.
    pipelined = _sized(limit - 50).replace(b"Connection: close\r\n", b"Connection: keep-alive\r\n") * 3 + _request(2)
    assert _exchange(port, pipelined)[0].count(b"HTTP/1.1 200 OK") == 4


def test_httptools_server_refuses_headers_past_the_limits():
    env = {"STRIBECK_MAX_HEADER_BYTES": str(LIMIT)}
    with LocalServer(env) as server:
        _check_limits(server.port, LIMIT)
        log = server.log()
    assert "Traceback" not in log


def _robots_count(port: int) -> float:
    """How many GET /v1/robots the app has answered (a route nothing else here calls)."""
    metrics = _exchange(port, b"GET /metrics HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n")[0]
    return sum(float(line.split()[-1]) for line in metrics.decode().splitlines()
               if line.startswith('stribeck_http_requests_total{endpoint="/v1/robots"'))


def test_a_streamed_huge_header_is_cut_at_the_default_limit_before_the_app():
    with LocalServer() as server:
        assert _status(_exchange(server.port, _sized(64 << 10))[0]) == 200  # the documented default, 64 KiB
        before = _robots_count(server.port)
        huge = _request(2, end=b"X-Huge: ").replace(b"/healthz", b"/v1/robots") + b"h" * (60 << 20)
        started = time.monotonic()
        response, sent = _exchange(server.port, huge, chunk=64 << 10)
        elapsed = time.monotonic() - started
        assert _status(response) == 431, response[:200]
        assert sent < 4 << 20 and elapsed < 5, (sent, elapsed)  # not 60 MiB: cut a few reads after 64 KiB
        # The app never saw the refused request: its metrics did not count it.
        assert _robots_count(server.port) == before


@pytest.fixture
def h11_server():
    previous = connections.ConnectionGuard.active
    app = create_app(Settings(max_header_bytes=LIMIT))
    config = uvicorn.Config(app, host=HOST, port=free_port(), http=connections.GuardedH11Protocol, ws="none",
                            log_level="warning", lifespan="on")
    server = uvicorn.Server(config)
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 60
    while not server.started:
        assert time.monotonic() < deadline and thread.is_alive(), "h11 server did not start"
        time.sleep(0.05)
    try:
        yield config.port
    finally:
        server.should_exit = True
        thread.join(30)
        connections.ConnectionGuard.active = previous


def test_h11_server_refuses_headers_past_the_limits(h11_server):
    _check_limits(h11_server, LIMIT)


def _upgrade(pad: int) -> bytes:
    """A WebSocket upgrade of /v1/stream whose headers carry ``pad`` bytes of padding."""
    return (b"GET /v1/stream HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
            b"Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n"
            b"X-Pad: " + b"p" * pad + b"\r\n\r\n")


def test_a_websocket_upgrade_is_held_to_the_same_header_limits():
    """The upgrade of /v1/stream is an HTTP request first: past the limit it is 431 and never
    switches; within it, the session opens (101) and the connection is the WebSocket's."""
    with LocalServer({"STRIBECK_MAX_HEADER_BYTES": str(LIMIT)}) as server:
        over, _ = _exchange(server.port, _upgrade(LIMIT))
        assert _status(over) == 431 and _problem(over)["errors"][0]["field"] == "headers"
        sock = socket.create_connection((HOST, server.port), timeout=10)
        try:
            sock.sendall(_upgrade(LIMIT // 2))
            assert _status(sock.recv(65536)) == 101
        finally:
            sock.close()
        log = server.log()
    assert "Traceback" not in log
