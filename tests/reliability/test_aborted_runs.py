"""A flood of simulations whose clients reset the connection mid-run leaves the server's memory flat.

Each client sends a ``/v1/simulate`` and resets the connection (RST, not FIN) a few milliseconds
later, while its run is in the job pool; the server stops the run at its next control step and
counts a 503 nobody reads. Before the fix each aborted run's frames, and with them every array of
the run, were kept alive by a reference cycle (the run's exception, its traceback and anyio's
future) until a full garbage collection: RSS climbed by hundreds of MiB over a few thousand runs.
"""

from __future__ import annotations

import json
import socket
import struct
import threading
import time

import httpx

from tests.reliability.server import HOST, LocalServer

WARM_UP = 500
ABORTED = 5000
#: 40 s at 10 ms: 4,001 samples per array, allocated when the run starts; the run (~0.1 s in the
#: compiled loop) is still going when its reset arrives, and stops at its next progress report.
BODY = json.dumps({"resolver": "qp", "duration": 40.0, "control_period": 0.01}).encode()
REQUEST = (b"POST /v1/simulate?max_points=2 HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
           b"Content-Length: %d\r\n\r\n" % len(BODY)) + BODY


def _abort_one(port: int) -> None:
    sock = socket.create_connection((HOST, port), timeout=10)
    try:
        sock.sendall(REQUEST)
        time.sleep(0.003)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))  # close sends RST
    finally:
        sock.close()


def _simulate_answers(url: str) -> dict[str, float]:
    """The server's count of /v1/simulate answers, by status."""
    counts = {}
    for line in httpx.get(url + "/metrics", timeout=30).text.splitlines():
        if line.startswith('stribeck_http_requests_total{endpoint="/v1/simulate"'):
            counts[line.split('status="')[1].split('"')[0]] = float(line.split()[-1])
    return counts


def test_rss_stays_flat_under_a_flood_of_aborted_simulations():
    # Slots to spare, so nearly every request runs (and is aborted) instead of a 429.
    with LocalServer({"STRIBECK_MAX_JOBS": "4"}) as server:
        stop = threading.Event()

        def client() -> None:
            # One client, not several: runs that have not seen their reset yet slow each other down
            # (the GIL), and the same number of aborted runs then takes twice as long. A server
            # that falls behind fills its accept queue, and then the connects wait.
            while not stop.is_set():
                _abort_one(server.port)

        thread = threading.Thread(target=client, daemon=True)
        thread.start()
        samples: list[tuple[float, int]] = []  # (aborted runs so far, RSS)
        started = time.monotonic()
        deadline = started + 100
        try:
            while True:
                counts = _simulate_answers(server.url)
                aborted = counts.get("503", 0.0)
                if aborted >= WARM_UP:
                    samples.append((aborted, server.rss_bytes()))
                if samples and aborted - samples[0][0] >= ABORTED:
                    break
                assert time.monotonic() < deadline, f"only {aborted:.0f} aborted runs in time: {counts}"
                time.sleep(0.2)
        finally:
            stop.set()
            thread.join(10)
        counts = _simulate_answers(server.url)
        log = server.log()
    baseline = samples[0][1]
    peak = max(rss for _, rss in samples)
    mib = [round(rss / 2**20, 1) for _, rss in samples[:: max(1, len(samples) // 12)]]
    assert peak <= 1.10 * baseline, f"RSS after warm-up {baseline / 2**20:.1f} MiB, peak {peak / 2**20:.1f} MiB: {mib}"
    # Nearly every run was aborted; 400: a reset before the body was in. A 200 is a run that
    # finished before its reset was seen: the reset races the run, and on a loaded machine it
    # loses about once in several thousand (measured: 1 of 5,765), so a few are allowed.
    assert set(counts) <= {"503", "429", "400", "200"}, counts
    assert counts.get("200", 0.0) <= 1e-3 * counts.get("503", 0.0), counts
    assert "Traceback" not in log
    print(f"\n{time.monotonic() - started:.1f} s: {samples[-1][0] - samples[0][0]:.0f} aborted runs after {WARM_UP} of warm-up: RSS "
          f"{baseline / 2**20:.1f} -> peak {peak / 2**20:.1f} MiB; samples {mib}")
