"""HTTP benchmark of the service: latency percentiles and req/s of POST /v1/resolve (pinv, gpm, qp)
beside a trivial endpoint (GET /healthz) on the same server, in the same run; and how throughput
grows with ``stribeck serve --workers N``.

Bounded and local only: ``stribeck serve`` on 127.0.0.1, driven by ``wrk`` (Debian package
``wrk``), each case for ``--duration`` seconds per round, cases interleaved over ``--rounds``
rounds, medians reported. Placement (when ``taskset`` exists and there are at least 2 CPUs): wrk on
the last CPU; one worker on CPU 0; N workers on all CPUs (then they share the last one with wrk).

Targets: at one connection, resolve p50 <= 400 us and p99 <= 2 ms (pinv, gpm, qp); with
``--workers 2``, throughput at 8 connections >= 1.4x one worker's.

    .venv/bin/python bench/bench_http.py --duration 5 --rounds 3               # 1 worker, 1 and 8 connections
    .venv/bin/python bench/bench_http.py --workers 1 2 --connections 8         # scaling with workers
    .venv/bin/python bench/bench_http.py --asgi                                # server CPU per request, no network

``--asgi`` calls the ASGI app in-process (no sockets, no wrk) and reports the CPU time
(``time.process_time``) each case costs the server: on a shared machine this is steadier than
wall-clock req/s.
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
P50_TARGET_US, P99_TARGET_US, WORKER_SCALING_TARGET = 400.0, 2000.0, 1.4


def resolve_body(resolver: str) -> str:
    return json.dumps({"resolver": resolver, "q": PAPER_Q0, "dq": DQ_NOW, "twist": TWIST})


TRIVIAL = "GET /healthz (trivial)"
CASES = {
    TRIVIAL: ("GET", "/healthz", None),
    "POST /v1/resolve pinv": ("POST", "/v1/resolve", resolve_body("pinv")),
    "POST /v1/resolve gpm": ("POST", "/v1/resolve", resolve_body("gpm")),
    "POST /v1/resolve qp": ("POST", "/v1/resolve", resolve_body("qp")),
}

PIN = True


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _can_pin() -> bool:
    return PIN and bool(shutil.which("taskset")) and (os.cpu_count() or 1) >= 2


def _pinned(cpus: str, command: list[str]) -> list[str]:
    return ["taskset", "-c", cpus, *command] if _can_pin() else command


def _cpus(workers: int) -> str:
    """CPUs of the server: CPU 0 for one worker, all of them for several."""
    return "0" if workers == 1 else f"0-{(os.cpu_count() or 1) - 1}"


WRK_CPU = str((os.cpu_count() or 1) - 1)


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
    command = _pinned(WRK_CPU, ["wrk", "-t1", f"-c{connections}", f"-d{int(duration)}s", "--latency", "-s", str(script), url])
    out = subprocess.run(command, capture_output=True, text=True, timeout=duration + 30, check=True).stdout
    percentiles = dict(re.findall(r"^\s*(50|99)(?:\.0+)?%\s+(\S+)\s*$", out, re.M))
    if set(percentiles) != {"50", "99"}:
        raise RuntimeError(f"cannot read wrk's latency distribution from:\n{out}")
    errors = re.search(r"Non-2xx or 3xx responses: (\d+)", out)
    return {
        "rps": float(re.search(r"Requests/sec:\s+([\d.]+)", out).group(1)),
        "p50": _seconds(percentiles["50"]),
        "p99": _seconds(percentiles["99"]),
        "errors": int(errors.group(1)) if errors else 0,
    }


def measure(workers: int, connections: list[int], duration: int, rounds: int) -> dict:
    """``{case: {connections: [wrk result per round]}}`` against one ``stribeck serve --workers N``."""
    port = _free_port()
    url = f"http://127.0.0.1:{port}"
    env = {**os.environ, "STRIBECK_LOG_LEVEL": "warning"}
    command = [str(STRIBECK), "serve", "--host", "127.0.0.1", "--port", str(port), "--workers", str(workers)]
    server = subprocess.Popen(_pinned(_cpus(workers), command), cwd=REPO, env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        wait_until_ready(url, server)
        with tempfile.TemporaryDirectory() as tmp:
            scripts = {name: (_script(m, b, Path(tmp), f"case{i}"), path) for i, (name, (m, path, b)) in enumerate(CASES.items())}
            for script, path in scripts.values():  # warm-up: caches, first-call imports, every worker
                run_wrk(url + path, script, max(connections), 1)
            raw: dict = {name: {c: [] for c in connections} for name in CASES}
            for _ in range(rounds):
                for c in connections:
                    for name, (script, path) in scripts.items():
                        raw[name][c].append(run_wrk(url + path, script, c, duration))
    finally:
        server.terminate()
        server.wait(30)
    return raw


def summarise(raw: dict) -> list[dict]:
    rows = []
    for name, by_connections in raw.items():
        for connections, runs in by_connections.items():
            rows.append({
                "case": name, "connections": connections,
                "rps": statistics.median(r["rps"] for r in runs),
                "p50_us": statistics.median(r["p50"] for r in runs) * 1e6,
                "p99_us": statistics.median(r["p99"] for r in runs) * 1e6,
                "errors": sum(r["errors"] for r in runs),
            })
    return rows


async def asgi_call(app, method: str, path: str, body: bytes) -> None:
    """One request through the ASGI ``app`` in-process (no sockets); RuntimeError unless it is a 200."""
    scope = {"type": "http", "asgi": {"version": "3.0"}, "http_version": "1.1", "method": method,
             "scheme": "http", "path": path, "raw_path": path.encode(), "query_string": b"", "root_path": "",
             "headers": [(b"host", b"127.0.0.1"), (b"content-type", b"application/json"),
                         (b"content-length", str(len(body)).encode())],
             "client": ("127.0.0.1", 1), "server": ("127.0.0.1", 8000)}
    delivered = False
    status = []

    async def receive():
        nonlocal delivered
        if not delivered:
            delivered = True
            return {"type": "http.request", "body": body, "more_body": False}
        return {"type": "http.disconnect"}

    async def send(message):
        if message["type"] == "http.response.start":
            status.append(message["status"])

    await app(scope, receive, send)
    if status != [200]:
        raise RuntimeError(f"{method} {path} answered {status}")


def asgi_cpu_costs(requests: int = 2000, repeats: int = 5) -> dict[str, float]:
    """Median over ``repeats`` of the CPU microseconds per request, per case, in-process."""
    import asyncio

    from service.app import create_app

    app = create_app()

    async def cost(method: str, path: str, raw: bytes) -> float:
        for _ in range(200):
            await asgi_call(app, method, path, raw)
        samples = []
        for _ in range(repeats):
            started = time.process_time()
            for _ in range(requests):
                await asgi_call(app, method, path, raw)
            samples.append((time.process_time() - started) / requests * 1e6)
        return statistics.median(samples)

    async def measure_all() -> dict[str, float]:
        async with app.router.lifespan_context(app):
            return {name: await cost(method, path, (body or "").encode()) for name, (method, path, body) in CASES.items()}

    return asyncio.run(measure_all())


def _verdict(ok: bool) -> str:
    return "met" if ok else "NOT met"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=int, default=5, help="whole seconds per case per round (<= 30)")
    parser.add_argument("--rounds", type=int, default=3, help="interleaved rounds (<= 5)")
    parser.add_argument("--connections", type=int, nargs="+", default=[1, 8])
    parser.add_argument("--workers", type=int, nargs="+", default=[1],
                        help="one server per value, measured in turn (e.g. 1 2: the scaling with workers)")
    parser.add_argument("--json", type=Path, help="also write the raw results here")
    parser.add_argument("--asgi", action="store_true", help="in-process server CPU per request instead of HTTP")
    parser.add_argument("--no-pin", action="store_true",
                        help="let the OS place server and wrk (better when other jobs load the CPUs)")
    args = parser.parse_args(argv)
    global PIN
    PIN = not args.no_pin
    if args.asgi:
        costs = asgi_cpu_costs()
        print(f"# in-process ASGI, CPU time per request (median of 5 x 2000); load average {os.getloadavg()[0]:.2f}")
        print("| endpoint | CPU us/request | x trivial |")
        print("|---|---:|---:|")
        for name, value in costs.items():
            print(f"| {name} | {value:.0f} | {value / costs[TRIVIAL]:.2f} |")
        return 0
    if not shutil.which("wrk"):
        print("wrk not found: apt-get install -y wrk", file=sys.stderr)
        return 2
    duration, rounds = max(1, min(args.duration, 30)), max(1, min(args.rounds, 5))
    load = os.getloadavg()
    results = {workers: summarise(measure(workers, args.connections, duration, rounds)) for workers in args.workers}

    placement = f"wrk on CPU {WRK_CPU}, 1 worker on CPU 0, N workers on CPUs {_cpus(2)}" if _can_pin() else "unpinned"
    print(f"# {rounds} rounds x {duration} s per case; {placement}; {os.cpu_count()} CPUs; "
          f"load average at start {load[0]:.2f}")
    print("| endpoint | workers | connections | req/s | x trivial | p50 (us) | p99 (us) | non-2xx |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for workers, rows in results.items():
        trivial = {r["connections"]: r["rps"] for r in rows if r["case"] == TRIVIAL}
        for r in rows:
            print(f"| {r['case']} | {workers} | {r['connections']} | {r['rps']:.0f} | {r['rps'] / trivial[r['connections']]:.2f} "
                  f"| {r['p50_us']:.0f} | {r['p99_us']:.0f} | {r['errors']} |")
    one = {(r["case"], r["connections"]): r for r in results.get(1, [])}
    resolve_at_one = [r for (case, c), r in one.items() if c == 1 and case != TRIVIAL]
    if resolve_at_one:
        worst_p50 = max(r["p50_us"] for r in resolve_at_one)
        worst_p99 = max(r["p99_us"] for r in resolve_at_one)
        print(f"\nresolve at 1 connection, 1 worker: worst p50 {worst_p50:.0f} us (target <= {P50_TARGET_US:.0f}: "
              f"{_verdict(worst_p50 <= P50_TARGET_US)}), worst p99 {worst_p99:.0f} us "
              f"(target <= {P99_TARGET_US:.0f}: {_verdict(worst_p99 <= P99_TARGET_US)})")
    for workers, rows in results.items():
        if workers == 1 or not one:
            continue
        for r in rows:
            base = one.get((r["case"], r["connections"]))
            if base and r["connections"] == max(args.connections):
                ratio = r["rps"] / base["rps"]
                target = f" (target >= {WORKER_SCALING_TARGET}: {_verdict(ratio >= WORKER_SCALING_TARGET)})" if workers == 2 else ""
                print(f"{r['case']}, {r['connections']} connections: {workers} workers / 1 = {ratio:.2f}x{target}")
    if args.json:
        args.json.write_text(json.dumps({"results": {str(k): v for k, v in results.items()}, "load_average": load}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
