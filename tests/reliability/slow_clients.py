"""Half-sent requests against 127.0.0.1, in a process of their own (so the well-behaved client the
test times shares no interpreter lock with them).

Each connection sends the headers of ``POST /v1/resolve`` with ``Content-Length: 500`` and then 12
bytes of the body, and waits. Printed (JSON): for every connection what ended it (``408``,
another status, ``reset``, ``eof`` without an answer, or ``open`` when still open at the end) and
the seconds from its connect to that end.

    python -m tests.reliability.slow_clients --port 8000 --count 2000 --wait 10
"""

from __future__ import annotations

import argparse
import json
import resource
import selectors
import socket
import time

HEAD = (b"POST /v1/resolve HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
        b"Content-Length: 500\r\n\r\n")
PARTIAL_BODY = b'{"resolver":'  # 12 of the 500 bytes announced


def raise_descriptor_limit(needed: int) -> None:
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    if soft != resource.RLIM_INFINITY and soft < needed:
        if hard != resource.RLIM_INFINITY and hard < needed:
            raise SystemExit(f"open-file hard limit {hard} < {needed} needed (ulimit -Hn)")
        resource.setrlimit(resource.RLIMIT_NOFILE, (needed, hard))


def half_sent_requests(port: int, count: int, wait: float) -> list[tuple[str, float]]:
    raise_descriptor_limit(count + 64)
    selector = selectors.DefaultSelector()
    started: dict[socket.socket, float] = {}
    received: dict[socket.socket, bytes] = {}
    outcomes: list[tuple[str, float]] = []
    for _ in range(count):
        sock = socket.create_connection(("127.0.0.1", port), timeout=10)
        started[sock] = time.monotonic()
        sock.sendall(HEAD + PARTIAL_BODY)
        sock.setblocking(False)
        received[sock] = b""
        selector.register(sock, selectors.EVENT_READ)
    end = time.monotonic() + wait
    while started and time.monotonic() < end:
        for key, _ in selector.select(timeout=max(0.0, end - time.monotonic())):
            sock = key.fileobj
            try:
                data = sock.recv(65536)
            except ConnectionResetError:
                data, outcome = None, "reset"
            else:
                if data:
                    received[sock] += data
                    continue
                head = received[sock]
                outcome = head.split(b" ", 2)[1].decode() if head.startswith(b"HTTP/1.1 ") else "eof"
            outcomes.append((outcome, time.monotonic() - started.pop(sock)))
            selector.unregister(sock)
            sock.close()
    for sock, t0 in started.items():
        outcomes.append(("open", time.monotonic() - t0))
        sock.close()
    return outcomes


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--port", type=int, required=True)
    parser.add_argument("--count", type=int, default=2000)
    parser.add_argument("--wait", type=float, default=10.0, help="seconds to wait after the last connect")
    args = parser.parse_args()
    print(json.dumps(half_sent_requests(args.port, args.count, args.wait)))


if __name__ == "__main__":
    main()
