"""HTTP benchmark of the service: req/s and latency percentiles of /v1/resolve (pinv, gpm, qp)
against a trivial endpoint (GET /healthz) on the same server, in the same run.

Bounded and local only: one ``stribeck serve`` worker on 127.0.0.1 (pinned to CPU 0 when
``taskset`` exists), driven by ``wrk`` (Debian package ``wrk``; pinned to CPU 1), each case for
``--duration`` seconds per round, cases interleaved over ``--rounds`` rounds, medians reported.
Targets (issue 4): resolve throughput >= 0.75x the trivial endpoint's; p50 <= 400 us at one
connection.

    .venv/bin/python bench/bench_http.py --duration 5 --rounds 3 [--json out.json]
    .venv/bin/python bench/bench_http.py --asgi        # server-side CPU per request, no network

``--asgi`` calls the ASGI app in-process (no sockets, no wrk) and reports the CPU time
(``time.process_time``) each case costs the server: on a shared machine this is steadier than
wall-clock req/s, and it shows what the resolve path adds to the trivial one. Two extra pinv rows:
the numerics replaced by a precomputed answer (the service's own share), and the request sent
through FastAPI's router instead of :mod:`service.fastpath`'s direct dispatch (what that saves).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx

REPO = Path(__file__).resolve().parents[1]
STRIBECK = Path(sys.executable).with_name("stribeck")
PAPER_Q0 = [-0.8726646259971648, -2.9670597283903604, 2.6179938779914944, -1.0471975511965976,
            2.2689280275926285, 2.9670597283903604, 0.0]
# Joints slow (below or near v_s = 3.49e-3 rad/s), as where the resolvers have work to do.
DQ_NOW = [0.002, -0.001, 0.0015, 0.0005, -0.002, 0.001, 0.0]
TWIST = [0.01, -0.005, 0.002, 0.001, 0.0, -0.002]
UNITS = {"us": 1e-6, "ms": 1e-3, "s": 1.0, "m": 60.0}


def resolve_body(resolver: str) -> str:
    return json.dumps({"resolver": resolver, "q": PAPER_Q0, "dq": DQ_NOW, "twist": TWIST})


CASES = {
    "GET /healthz (trivial)": ("GET", "/healthz", None),
    "POST /v1/resolve pinv": ("POST", "/v1/resolve", resolve_body("pinv")),
    "POST /v1/resolve gpm": ("POST", "/v1/resolve", resolve_body("gpm")),
    "POST /v1/resolve qp": ("POST", "/v1/resolve", resolve_body("qp")),
}


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


PIN = True


def _pinned(cpu: int, command: list[str]) -> list[str]:
    if not PIN or not shutil.which("taskset") or os.cpu_count() < 2:
        return command
    return ["taskset", "-c", str(cpu), *command]


def wait_until_ready(url: str, server: subprocess.Popen, timeout: float = 60.0) -> None:
    """Poll ``/readyz`` until 200; RuntimeError if ``server`` exits or ``timeout`` s pass."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            if httpx.get(url + "/readyz", timeout=2).status_code == 200:
                return
        except httpx.TransportError:
            pass
        if time.monotonic() > deadline or server.poll() is not None:
            raise RuntimeError("server did not become ready")
        time.sleep(0.2)


def _script(method: str, body: str | None, directory: Path, name: str) -> Path:
    path = directory / f"{name}.lua"
    lines = [f'wrk.method = "{method}"']
    if body is not None:
        lines += ['wrk.headers["Content-Type"] = "application/json"', f"wrk.body = [[{body}]]"]
    path.write_text("\n".join(lines) + "\n")
    return path


def _seconds(text: str) -> float:
    match = re.fullmatch(r"([\d.]+)(us|ms|s|m)", text)
    return float(match.group(1)) * UNITS[match.group(2)]


def run_wrk(url: str, script: Path, connections: int, duration: float) -> dict:
    command = _pinned(1, ["wrk", "-t1", f"-c{connections}", f"-d{int(duration)}s", "--latency", "-s", str(script), url])
    out = subprocess.run(command, capture_output=True, text=True, timeout=duration + 30, check=True).stdout
    percentiles = dict(re.findall(r"^\s*(50|99)(?:\.0+)?%\s+(\S+)\s*$", out, re.M))
    if set(percentiles) != {"50", "99"}:
        raise RuntimeError(f"cannot read wrk's latency distribution from:\n{out}")
    errors = re.search(r"Non-2xx or 3xx responses: (\d+)", out)
    socket_errors = re.search(r"Socket errors: (.*)$", out, re.M)
    return {
        "rps": float(re.search(r"Requests/sec:\s+([\d.]+)", out).group(1)),
        "p50": _seconds(percentiles["50"]),
        "p99": _seconds(percentiles["99"]),
        "errors": int(errors.group(1)) if errors else 0,
        "socket_errors": socket_errors.group(1) if socket_errors else "",
    }


def asgi_cpu_costs(requests: int = 2000, repeats: int = 5) -> dict[str, float]:
    """Median over ``repeats`` of the CPU microseconds per request, per case, in-process."""
    import asyncio

    from service.app import create_app

    app = create_app()

    async def call(method: str, path: str, body: bytes) -> None:
        scope = {"type": "http", "asgi": {"version": "3.0"}, "http_version": "1.1", "method": method,
                 "scheme": "http", "path": path, "raw_path": path.encode(), "query_string": b"", "root_path": "",
                 "headers": [(b"host", b"127.0.0.1"), (b"content-type", b"application/json"),
                             (b"content-length", str(len(body)).encode())],
                 "client": ("127.0.0.1", 1), "server": ("127.0.0.1", 8000)}
        delivered = False

        async def receive():
            nonlocal delivered
            if not delivered:
                delivered = True
                return {"type": "http.request", "body": body, "more_body": False}
            return {"type": "http.disconnect"}

        status = []

        async def send(message):
            if message["type"] == "http.response.start":
                status.append(message["status"])

        await app(scope, receive, send)
        if status != [200]:
            raise RuntimeError(f"{method} {path} answered {status}")

    async def cost(method: str, path: str, raw: bytes) -> float:
        for _ in range(200):
            await call(method, path, raw)
        samples = []
        for _ in range(repeats):
            started = time.process_time()
            for _ in range(requests):
                await call(method, path, raw)
            samples.append((time.process_time() - started) / requests * 1e6)
        return statistics.median(samples)

    async def measure() -> dict[str, float]:
        costs = {name: await cost(method, path, (body or "").encode()) for name, (method, path, body) in CASES.items()}
        # The service's own share of a resolve: the same request with the numerics (J* and the
        # resolver) replaced by a precomputed answer; parsing, validation, metrics and JSON remain.
        from schemas.resolve import ResolveRequest
        from service.routers import resolve as resolve_router

        raw = resolve_body("pinv").encode()
        answer = resolve_router.run_resolve(app.state.robots.get("paper_arm"), ResolveRequest.model_validate_json(raw).root)
        real, resolve_router.run_resolve = resolve_router.run_resolve, lambda *args, **kwargs: answer
        try:
            costs["POST /v1/resolve pinv, numerics stubbed"] = await cost("POST", "/v1/resolve", raw)
        finally:
            resolve_router.run_resolve = real
        # What the direct dispatch of service.fastpath saves: the same request through FastAPI's
        # router (routing, dependency solving, exit stacks, exception wrappers), as before it.
        from service.fastpath import DirectRouteMiddleware

        async def through_router(self, scope, receive, send):
            await self.app(scope, receive, send)

        direct, DirectRouteMiddleware.__call__ = DirectRouteMiddleware.__call__, through_router
        try:
            costs["POST /v1/resolve pinv, through FastAPI's router"] = await cost("POST", "/v1/resolve", raw)
        finally:
            DirectRouteMiddleware.__call__ = direct
        return costs

    return asyncio.run(measure())


def resolve_latency_under_simulation(url: str, requests: int = 200) -> dict[str, tuple[float, float]]:
    """Sequential gpm resolves (p50, p99 in us), with the server idle and while a simulation runs."""
    import threading

    body = resolve_body("gpm").encode()
    headers = {"Content-Type": "application/json"}

    def latencies(client: httpx.Client) -> tuple[float, float]:
        samples = []
        for _ in range(requests):
            started = time.perf_counter()
            client.post(url + "/v1/resolve", content=body, headers=headers).raise_for_status()
            samples.append((time.perf_counter() - started) * 1e6)
        samples.sort()
        return statistics.median(samples), samples[int(0.99 * len(samples)) - 1]

    with httpx.Client() as client:
        idle = latencies(client)
        simulation = threading.Thread(target=lambda: httpx.post(
            url + "/v1/simulate?max_points=2", json={"resolver": "pinv", "duration": 4000.0}, timeout=120))
        simulation.start()
        time.sleep(0.3)
        busy = latencies(client)
        simulation.join()
    return {"idle": idle, "during a simulation": busy}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=int, default=5, help="whole seconds per case per round (<= 30)")
    parser.add_argument("--rounds", type=int, default=3, help="interleaved rounds (<= 5)")
    parser.add_argument("--connections", type=int, nargs="+", default=[1, 8])
    parser.add_argument("--json", type=Path, help="also write the raw results here")
    parser.add_argument("--asgi", action="store_true", help="in-process server CPU per request instead of HTTP")
    parser.add_argument("--under-simulation", action="store_true",
                        help="resolve latency (one connection) idle and while a 4000 s simulation runs")
    parser.add_argument("--no-pin", action="store_true",
                        help="let the OS place server and wrk (better when other jobs load the CPUs)")
    args = parser.parse_args(argv)
    global PIN
    PIN = not args.no_pin
    if args.asgi:
        costs = asgi_cpu_costs()
        trivial = costs[next(iter(CASES))]
        print(f"# in-process ASGI, CPU time per request (median of 5 x 2000); load average {os.getloadavg()[0]:.2f}")
        print("| endpoint | CPU us/request | x trivial | added to trivial (us) |")
        print("|---|---:|---:|---:|")
        for name, cost in costs.items():
            print(f"| {name} | {cost:.0f} | {cost / trivial:.2f} | {cost - trivial:.0f} |")
        return 0
    if not shutil.which("wrk"):
        print("wrk not found: apt-get install -y wrk", file=sys.stderr)
        return 2
    duration, rounds = max(1, min(args.duration, 30)), min(args.rounds, 5)

    port = _free_port()
    url = f"http://127.0.0.1:{port}"
    env = {**os.environ, "STRIBECK_LOG_LEVEL": "warning"}
    server = subprocess.Popen(_pinned(0, [str(STRIBECK), "serve", "--host", "127.0.0.1", "--port", str(port),
                                          "--workers", "1"]), cwd=REPO, env=env)
    try:
        wait_until_ready(url, server)
        if args.under_simulation:
            results = resolve_latency_under_simulation(url)
            print(f"# sequential gpm resolves, 1 connection, 200 each; load average {os.getloadavg()[0]:.2f}")
            print("| server | p50 (us) | p99 (us) |\n|---|---:|---:|")
            for name, (p50, p99) in results.items():
                print(f"| {name} | {p50:.0f} | {p99:.0f} |")
            return 0
        with tempfile.TemporaryDirectory() as tmp:
            scripts = {name: (_script(m, b, Path(tmp), f"case{i}"), path) for i, (name, (m, path, b)) in enumerate(CASES.items())}
            for name, (script, path) in scripts.items():  # warm-up: caches, first-call imports
                run_wrk(url + path, script, 1, 1)
            raw: dict = {name: {c: [] for c in args.connections} for name in CASES}
            load = os.getloadavg()
            for _ in range(rounds):
                for connections in args.connections:
                    for name, (script, path) in scripts.items():
                        raw[name][connections].append(run_wrk(url + path, script, connections, duration))
    finally:
        server.terminate()
        server.wait(30)

    trivial = {c: statistics.median(r["rps"] for r in raw[next(iter(CASES))][c]) for c in args.connections}
    placement = "server on CPU 0, wrk on CPU 1" if PIN else "unpinned"
    print(f"# {rounds} rounds x {duration:g} s per case, 1 worker, {placement}; load average at start {load[0]:.2f}")
    print("| endpoint | connections | req/s | x trivial | p50 (us) | p99 (us) | non-2xx |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    summary = []
    for name in CASES:
        for connections in args.connections:
            runs = raw[name][connections]
            rps = statistics.median(r["rps"] for r in runs)
            p50 = statistics.median(r["p50"] for r in runs) * 1e6
            p99 = statistics.median(r["p99"] for r in runs) * 1e6
            errors = sum(r["errors"] for r in runs)
            summary.append({"case": name, "connections": connections, "rps": rps, "ratio": rps / trivial[connections],
                            "p50_us": p50, "p99_us": p99, "errors": errors})
            print(f"| {name} | {connections} | {rps:.0f} | {rps / trivial[connections]:.2f} | {p50:.0f} | {p99:.0f} | {errors} |")
    if args.json:
        args.json.write_text(json.dumps({"summary": summary, "raw": raw, "load_average": load}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
