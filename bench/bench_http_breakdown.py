"""Where a request's time goes under uvicorn: the pieces of GET /healthz and POST /v1/resolve
(pinv, gpm, qp), and GET /v1/robots as an ordinary FastAPI route, timed inside a real server
driven by wrk (bounded, 127.0.0.1 only).

``bench/bench_http.py --asgi`` times the app in an in-process loop whose ``send`` does nothing;
this one times the same pieces where issue 4's targets are measured. For each case it starts a
server like ``stribeck serve`` (1 worker, uvloop + httptools, pinned to CPU 0) in a child process
whose functions below are wrapped in ``perf_counter`` timers, warms it up with wrk (CPU 1), resets
the timers (SIGUSR1), runs wrk for ``--duration`` s, and stops the child (SIGUSR2), which writes
its timers. Reported per request, in us:

- ``wall``: 1 / throughput; with the worker saturated (8 connections) this is what one request
  costs the server; at 1 connection it includes the server's idle wait for wrk's next request;
- ``in app``: uvicorn's call of the ASGI app, from the scope to the last ``send`` returning;
- ``uvicorn outside the app``: wall - in app (reading and parsing the request, the event loop);
- ``write: headers`` / ``write: body``: uvicorn's ``send`` of ``http.response.start`` and of
  ``http.response.body``, each one ``transport.write`` (a send(2) on the socket);
- the resolve pieces: endpoint (parse + resolve + response), parse_body (JSON + validation),
  configuration + J* (Pinocchio crba, frame Jacobian, eq. 4), resolver (``solvers.resolvers.resolve``:
  pseudo-inverse, resolver, diagnostics), metrics record, result_to_wire, json_response (orjson).

Each timer adds ~0.25 us (sync) to ~0.4 us (async) to what it wraps, measured in a loop. A
resolve passes eight (the endpoint's and seven inside it), a /healthz one; both also pass the
app's and the two sends'. Nested pieces are included in their parents. The cases are run in
``--rounds`` interleaved rounds; every cell is the median over the rounds.

    .venv/bin/python bench/bench_http_breakdown.py --duration 5 --rounds 3 [--connections 8]   # ~2 min
"""

from __future__ import annotations

import argparse
import asyncio
import collections
import json
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "bench"))

from bench_http import _free_port, _pinned, _script, resolve_body, run_wrk, wait_until_ready  # noqa: E402

CASES = {
    "GET /healthz (trivial)": ("GET", "/healthz", None),
    "POST /v1/resolve pinv": ("POST", "/v1/resolve", "pinv"),
    "POST /v1/resolve gpm": ("POST", "/v1/resolve", "gpm"),
    "POST /v1/resolve qp": ("POST", "/v1/resolve", "qp"),
    # An ordinary FastAPI route (router, dependencies, response model): what the trivial endpoint
    # cost before it shared resolve's direct dispatch (service.fastpath).
    "GET /v1/robots (FastAPI route)": ("GET", "/v1/robots", None),
}
ROWS = [  # (label, timer key); None = computed
    ("wall (1 / throughput)", None),
    ("uvicorn outside the app", None),
    ("in app", "app"),
    ("write: headers (transport.write)", "send http.response.start"),
    ("write: body (transport.write)", "send http.response.body"),
    ("endpoint", "endpoint"),
    ("parse_body (JSON + validation)", "parse_body"),
    ("configuration", "configuration"),
    ("J* (crba, frame Jacobian, eq. 4)", "generalized_jacobian"),
    ("resolver + diagnostics", "resolve"),
    ("metrics record", "record_resolution"),
    ("result_to_wire", "result_to_wire"),
    ("json_response (orjson)", "json_response"),
]


# ----------------------------------------------------------------------------- child: the server
def _serve_instrumented(port: int, out: Path) -> None:
    perf_counter = time.perf_counter
    timers: dict[str, list] = collections.defaultdict(lambda: [0, 0.0])

    def timed(owner, name: str, key: str | None = None) -> None:
        function, key = getattr(owner, name), key or name
        if asyncio.iscoroutinefunction(function):
            async def wrapper(*args, **kwargs):
                start = perf_counter()
                try:
                    return await function(*args, **kwargs)
                finally:
                    entry = timers[key]
                    entry[0] += 1
                    entry[1] += perf_counter() - start
        else:
            def wrapper(*args, **kwargs):
                start = perf_counter()
                try:
                    return function(*args, **kwargs)
                finally:
                    entry = timers[key]
                    entry[0] += 1
                    entry[1] += perf_counter() - start
        setattr(owner, name, wrapper)

    import service.routers.health as health
    import service.routers.resolve as resolve
    import service.translate as translate
    import solvers.model as model

    # On the route objects themselves: service.fastpath calls ``route.endpoint`` of the route it holds.
    timed(resolve.RESOLVE_ROUTE, "endpoint")
    timed(health.HEALTHZ_ROUTE, "endpoint")
    for name in ("parse_body", "result_to_wire", "json_response"):
        timed(resolve, name)
    for name in ("configuration", "resolve"):
        timed(translate, name)
    timed(model.FreeFloatingModel, "generalized_jacobian")

    import uvicorn
    from service.app import create_app

    app = create_app()
    timed(app.state.metrics, "record_resolution")

    async def instrumented(scope, receive, send):
        if scope["type"] != "http":
            await app(scope, receive, send)
            return

        async def timed_send(message):
            start = perf_counter()
            await send(message)
            entry = timers["send " + message["type"]]
            entry[0] += 1
            entry[1] += perf_counter() - start

        start = perf_counter()
        await app(scope, receive, timed_send)
        entry = timers["app"]
        entry[0] += 1
        entry[1] += perf_counter() - start

    signal.signal(signal.SIGUSR1, lambda *_: timers.clear())
    config = uvicorn.Config(instrumented, host="127.0.0.1", port=port, log_level="warning", access_log=False,
                            server_header=False, lifespan="on")
    # The lifespan of `instrumented` is app's (it forwards non-http scopes), as under `stribeck serve`.
    server = uvicorn.Server(config)
    # SIGUSR2 stops the server and returns from run() (after SIGTERM uvicorn re-raises the signal).
    signal.signal(signal.SIGUSR2, lambda *_: setattr(server, "should_exit", True))
    server.run()
    out.write_text(json.dumps({key: {"count": n, "seconds": s} for key, (n, s) in timers.items()}))


# ----------------------------------------------------------------------------- parent: the driver
def _wrk_rps(url: str, script: Path, connections: int, duration: int) -> float:
    """wrk's req/s (:func:`bench_http.run_wrk`); refuses a run with failed requests."""
    result = run_wrk(url, script, connections, duration)
    if result["errors"] or result["socket_errors"]:
        raise RuntimeError(f"wrk saw failed requests on {url} ({result}); not timing them")
    return result["rps"]


def _measure_case(method: str, path: str, resolver: str | None, connections: int, duration: int, tmp: Path) -> dict:
    port, out = _free_port(), tmp / f"timers-{time.monotonic_ns()}.json"
    script = _script(method, None if resolver is None else resolve_body(resolver), tmp, f"case-{time.monotonic_ns()}")
    child = subprocess.Popen(_pinned(0, [sys.executable, __file__, "--child", str(port), str(out)]), cwd=REPO,
                             env={**os.environ, "STRIBECK_LOG_LEVEL": "warning"})
    url = f"http://127.0.0.1:{port}"
    try:
        wait_until_ready(url, child)
        _wrk_rps(url + path, script, connections, 1)  # warm-up
        child.send_signal(signal.SIGUSR1)
        time.sleep(0.1)
        rps = _wrk_rps(url + path, script, connections, duration)
    finally:
        child.send_signal(signal.SIGUSR2)
        try:
            child.wait(60)
        except subprocess.TimeoutExpired:
            child.kill()
            child.wait()
            raise
    timers = json.loads(out.read_text())
    requests = timers["app"]["count"]
    row = {"rps": rps, "wall (1 / throughput)": 1e6 / rps}
    for label, key in ROWS:
        if key is not None and key in timers:
            row[label] = 1e6 * timers[key]["seconds"] / requests
    row["uvicorn outside the app"] = row["wall (1 / throughput)"] - row["in app"]
    return row


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=int, default=5, help="whole seconds per case (<= 30)")
    parser.add_argument("--rounds", type=int, default=3, help="interleaved rounds (<= 5)")
    parser.add_argument("--connections", type=int, default=8, help="wrk connections (<= 64)")
    parser.add_argument("--child", nargs=2, metavar=("PORT", "OUT"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        _serve_instrumented(int(args.child[0]), Path(args.child[1]))
        return 0
    # A SIGTERM (e.g. from `timeout`) unwinds through the finally blocks that stop the child server.
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    if not shutil.which("wrk"):
        print("wrk not found: apt-get install -y wrk", file=sys.stderr)
        return 2
    duration, connections = max(1, min(args.duration, 30)), max(1, min(args.connections, 64))
    rounds = max(1, min(args.rounds, 5))
    load = os.getloadavg()[0]
    runs: dict[str, list[dict]] = {name: [] for name in CASES}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(rounds):
            for name, case in CASES.items():
                runs[name].append(_measure_case(*case, connections, duration, Path(tmp)))
    rows = {name: {key: statistics.median(run[key] for run in cases) for key in cases[0]} for name, cases in runs.items()}
    names = list(rows)
    print(f"# per request (us) under uvicorn, 1 worker on CPU 0, wrk on CPU 1, {connections} connections, "
          f"median of {rounds} x {duration} s per case; load average at start {load:.2f}; "
          f"finished {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}")
    print("| piece | " + " | ".join(names) + " |")
    print("|---|" + "---:|" * len(names))
    print("| req/s | " + " | ".join(f"{rows[n]['rps']:.0f}" for n in names) + " |")
    print("| × trivial | " + " | ".join(f"{rows[n]['rps'] / rows[names[0]]['rps']:.2f}" for n in names) + " |")
    for label, _ in ROWS:
        cells = [f"{rows[n][label]:.1f}" if label in rows[n] else "" for n in names]
        print(f"| {label} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
