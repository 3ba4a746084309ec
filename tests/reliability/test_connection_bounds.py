"""The bound on open connections, on a real server: beyond it, a fast 503 with Retry-After; far
beyond it, an immediate close; and normal service again once the crowd has gone.
"""

from __future__ import annotations

import json
import socket
import time

from tests.reliability.raw_http import KeepAliveClient
from tests.reliability.server import HOST, LocalServer

BOUND = 16
HARD_BOUND = BOUND + 16  # service.connections.hard_connection_bound: max_connections + max(16, max // 4)
SETTINGS = {"STRIBECK_MAX_CONNECTIONS": str(BOUND), "STRIBECK_KEEP_ALIVE_TIMEOUT_SECONDS": "60",
            "STRIBECK_REQUEST_TIMEOUT_SECONDS": "30", "STRIBECK_RETRY_AFTER_SECONDS": "2"}


def _wait_for(condition, timeout: float = 10.0) -> None:
    end = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < end, "condition not met in time"
        time.sleep(0.05)


def test_connections_beyond_the_bound_get_a_fast_503_then_service_resumes():
    with LocalServer(SETTINGS) as server:
        # WebSocket upgrades of a path that is no WebSocket route are refused (403, no session) and
        # leave nothing counted behind: the upgraded connection is uncounted when it closes.
        for _ in range(BOUND + 4):
            upgrade = KeepAliveClient(server.port)
            status, _, _ = upgrade.request("GET", "/healthz", headers={
                "Connection": "Upgrade", "Upgrade": "websocket", "Sec-WebSocket-Version": "13",
                "Sec-WebSocket-Key": "dGhlIHNhbXBsZSBub25jZQ=="})
            assert status == 403
            upgrade.close()
        time.sleep(0.5)

        # BOUND keep-alive connections, each served once and held open.
        held = [KeepAliveClient(server.port) for _ in range(BOUND)]
        for client in held:
            assert client.request("GET", "/healthz")[0] == 200

        # Above the bound: a 503 problem with Retry-After, at once, and the connection closed.
        for _ in range(3):
            extra = KeepAliveClient(server.port)
            t0 = time.perf_counter()
            status, headers, body = extra.request("GET", "/healthz")
            elapsed = time.perf_counter() - t0
            assert status == 503, body
            assert headers["retry-after"] == "2"
            assert headers["content-type"] == "application/problem+json"
            assert "connections open" in json.loads(body)["detail"]
            assert elapsed < 1.0, elapsed
            assert extra.sock.recv(1) == b""  # closed by the server
            extra.close()

        # Up to the hard bound, connections wait for their 503; beyond it they are closed unanswered.
        waiting = [socket.create_connection((HOST, server.port), timeout=10) for _ in range(HARD_BOUND - BOUND)]
        time.sleep(0.5)  # let the server accept them
        beyond = socket.create_connection((HOST, server.port), timeout=10)
        try:
            assert beyond.recv(1) == b""
        except ConnectionResetError:
            pass
        beyond.close()
        for sock in waiting:
            sock.sendall(b"GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
            assert sock.recv(65536).startswith(b"HTTP/1.1 503 ")
            sock.close()

        # The crowd leaves: the next client is served, and /metrics counted what was refused.
        for client in held:
            client.close()
        time.sleep(0.5)
        client = KeepAliveClient(server.port)
        assert client.request("GET", "/healthz")[0] == 200
        _, _, metrics = client.request("GET", "/metrics")
        client.close()
    refused = next(float(line.split()[-1]) for line in metrics.decode().splitlines()
                   if line.startswith('stribeck_connections_refused_total{reason="connections"}'))
    assert refused == 3 + 1 + (HARD_BOUND - BOUND)
