"""Slow and broken clients against a real server: every request not received in time is cut off.

2,000 connections each send the headers of ``POST /v1/resolve`` (``Content-Length: 500``) and 12
bytes of the body, from a process of their own. With a 2 s deadline, each must end with a 408
(or a reset) no sooner than the deadline and within the deadline plus a margin (2 s plus three
times what as many fresh connections cost this server, measured in the same run); the server's open
descriptors must come back to their count before the burst; a well-behaved keep-alive client's
resolve p99 during the burst must stay within 5x its p99 just before it (same run, same
client); and /metrics must count the timeouts. Separate cases: a connection that sends half
its headers, or nothing at all, gets the 408 too; a slow but steady upload that completes in time
is served.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time

import numpy as np

from tests.reliability.raw_http import KeepAliveClient
from tests.reliability.server import HOST, REPO, LocalServer
from tests.service.conftest import resolve_body

DEADLINE = 2.0
#: Seconds past the deadline allowed for the last of 2,000 connections, plus three times what
#: 2,000 fresh connections cost this server in this run (measured just before the burst): the
#: server accepts them one by one and the deadline counts from its accept, so on a 2-core machine
#: shared with other work the last is accepted late (the factor covers the load changing).
MARGIN = 2.0
LOAD_FACTOR = 3.0
HALF_SENT = 2000
SETTINGS = {"STRIBECK_REQUEST_TIMEOUT_SECONDS": str(DEADLINE), "STRIBECK_MAX_CONNECTIONS": "4096"}


def open_descriptors(pid: int) -> int:
    return len(os.listdir(f"/proc/{pid}/fd"))


def timed_resolves(client: KeepAliveClient, count: int | None = None, until=None) -> list[float]:
    body = resolve_body("gpm")
    seconds = []
    while (count is not None and len(seconds) < count) or (until is not None and until()):
        t0 = time.perf_counter()
        status, _, _ = client.request("POST", "/v1/resolve", body)
        seconds.append(time.perf_counter() - t0)
        assert status == 200
    return seconds


def seconds_per_connection(port: int, count: int = 100) -> float:
    """A fresh connection, one GET /healthz, a close: the server's cost of a connection, end to end."""
    t0 = time.perf_counter()
    for _ in range(count):
        client = KeepAliveClient(port)
        assert client.request("GET", "/healthz")[0] == 200
        client.close()
    return (time.perf_counter() - t0) / count


def metric(text: str, series: str) -> float:
    return next(float(line.split()[-1]) for line in text.splitlines() if line.startswith(series + " "))


def test_two_thousand_half_sent_requests_are_cut_at_the_deadline(capsys):
    with LocalServer(SETTINGS) as server:
        client = KeepAliveClient(server.port)
        timed_resolves(client, 200)  # warm: first-call costs stay out of the idle figure
        margin = MARGIN + LOAD_FACTOR * HALF_SENT * seconds_per_connection(server.port)
        baseline = open_descriptors(server.pid)
        idle = timed_resolves(client, 400)

        attack = subprocess.Popen(
            [sys.executable, "-m", "tests.reliability.slow_clients", "--port", str(server.port),
             "--count", str(HALF_SENT), "--wait", str(DEADLINE + margin + 1)],
            cwd=REPO, stdout=subprocess.PIPE, text=True,
        )
        burst = timed_resolves(client, until=lambda: attack.poll() is None)
        outcomes = json.loads(attack.communicate(timeout=120)[0])

        deadline = time.monotonic() + 5
        while open_descriptors(server.pid) > baseline and time.monotonic() < deadline:
            time.sleep(0.05)
        after = open_descriptors(server.pid)
        _, _, metrics = client.request("GET", "/metrics")
        client.close()

    ends = [outcome for outcome, _ in outcomes]
    seconds = np.array([elapsed for _, elapsed in outcomes])
    idle_p99, burst_p99 = np.percentile(idle, 99) * 1e3, np.percentile(burst, 99) * 1e3
    with capsys.disabled():
        print(f"\nhalf-sent: {len(outcomes)} ends {dict(zip(*np.unique(ends, return_counts=True)))}, "
              f"connect-to-end {seconds.min():.2f}..{seconds.max():.2f} s (margin {margin:.1f} s); descriptors {baseline} -> {after}; "
              f"resolve p99 idle {idle_p99:.2f} ms ({len(idle)}), burst {burst_p99:.2f} ms ({len(burst)})")
    assert len(outcomes) == HALF_SENT
    assert set(ends) <= {"408", "reset"}, sorted(set(ends))
    assert seconds.min() >= DEADLINE - 0.05  # the deadline cut them, not something earlier
    assert seconds.max() <= DEADLINE + margin
    assert after <= baseline
    assert burst_p99 <= 5 * idle_p99
    assert len(burst) >= 100  # the client kept working through the burst
    timeouts = metric(metrics.decode(), 'stribeck_request_timeouts_total{phase="body"}')
    assert timeouts >= ends.count("408")


def _until_closed(sock: socket.socket) -> tuple[bytes, float]:
    t0 = time.monotonic()
    data = b""
    while chunk := sock.recv(65536):
        data += chunk
    return data, time.monotonic() - t0


def test_half_headers_silence_and_slow_uploads():
    with LocalServer(SETTINGS) as server:
        # Half a header line, then nothing: uvicorn never calls the app; the protocol answers.
        half_headers = socket.create_connection((HOST, server.port), timeout=10)
        half_headers.sendall(b"POST /v1/resolve HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Ty")
        silent = socket.create_connection((HOST, server.port), timeout=10)
        for sock in (half_headers, silent):
            data, elapsed = _until_closed(sock)
            assert data.startswith(b"HTTP/1.1 408 "), data[:100]
            assert b"application/problem+json" in data and b'"status":408' in data
            assert elapsed <= DEADLINE + MARGIN
            sock.close()

        # A steady upload, 1 s in all, completes before the deadline: served.
        payload = json.dumps(resolve_body()).encode()
        upload = socket.create_connection((HOST, server.port), timeout=10)
        upload.sendall(b"POST /v1/resolve HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                       b"Content-Length: %d\r\n\r\n" % len(payload))
        pieces = np.array_split(np.frombuffer(payload, dtype=np.uint8), 10)
        for piece in pieces:
            time.sleep(0.1)
            upload.sendall(piece.tobytes())
        head = upload.recv(65536)
        assert head.startswith(b"HTTP/1.1 200 "), head[:200]
        upload.close()

        # Keep-alive: after a response the next request gets a fresh deadline of its own.
        client = KeepAliveClient(server.port)
        assert client.request("GET", "/healthz")[0] == 200
        time.sleep(DEADLINE + 0.5)  # idle longer than the deadline, within the keep-alive timeout
        assert client.request("GET", "/healthz")[0] == 200
        client.close()
