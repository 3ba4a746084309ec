"""Bounded load test: mixed resolve / kinematics / simulate traffic against a uvicorn on 127.0.0.1.

    .venv/bin/python bench/load_test.py                      # 60 s, 32 connections, own server
    .venv/bin/python bench/load_test.py --duration 15 --json out.json
    .venv/bin/python bench/load_test.py --url http://127.0.0.1:8000   # an already running server

Every connection is one client task that sends a request, waits for the answer and sends the next
(closed loop, no think time). Most tasks send resolves (pinv, gpm, qp in turn) and kinematics at
random states of the paper arm; a few send simulations, more than the server's job cap
(``STRIBECK_MAX_JOBS``, default 2) so that the cap is exercised: a refused simulation must be a
429 (or 503) with Retry-After, answered at once, never a queue. While it runs, a sampler reads
the server's RSS (when this script started the server) and ``stribeck_jobs_running`` from
/metrics once a second.

Reported: per request kind, count, statuses and latency p50/p95/p99 (ms); errors (transport
errors, 5xx, any unexpected status); the largest number of jobs seen running; RSS at start and
end of the steady part and its slope (MiB/min). Exit status 1 when :func:`verdict` finds a
problem. Traffic never leaves 127.0.0.1; the run stops by itself after ``--duration`` seconds.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import random
import sys
import time
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import httpx
import numpy as np

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from tests.reliability.server import HOST, LocalServer  # noqa: E402

PAPER_Q0 = np.deg2rad([-50.0, -170.0, 150.0, -60.0, 130.0, 170.0, 0.0])
V_S = np.deg2rad(0.2)
#: Statuses a request kind may answer without it being an error.
ALLOWED = {"resolve": {200}, "kinematics": {200}, "simulate": {200, 429, 503}}
SIMULATE_BODY = {"resolver": "gpm"}  # the paper's scenario: 400 control steps, ~0.3 s of work
#: Fraction of the run skipped before judging memory (imports, first allocations, caches).
WARM_UP = 0.25


@dataclass
class Record:
    latencies: dict[str, list[float]] = field(default_factory=lambda: defaultdict(list))
    statuses: dict[str, Counter] = field(default_factory=lambda: defaultdict(Counter))
    errors: list[str] = field(default_factory=list)
    rss: list[tuple[float, int]] = field(default_factory=list)
    jobs_running_max: float = 0.0
    refused_retry_after: set[str] = field(default_factory=set)


def request_pool(seed: int = 6, size: int = 256) -> list[tuple[str, str, dict]]:
    """(kind, path, body) for resolves and kinematics at random states near the paper's pose."""
    rng = np.random.default_rng(seed)
    pool = []
    resolvers = ("pinv", "gpm", "qp")
    for i in range(size):
        q = (PAPER_Q0 + rng.normal(size=7) * 0.3).tolist()
        if i % 4 == 3:
            pool.append(("kinematics", "/v1/kinematics", {"q": q}))
            continue
        pool.append(("resolve", "/v1/resolve", {
            "resolver": resolvers[i % 3],
            "q": q,
            "dq": (rng.normal(size=7) * 3 * V_S).tolist(),
            "twist": (rng.normal(size=6) * 0.01).tolist(),
        }))
    return pool


class Connection:
    """One keep-alive HTTP/1.1 connection over asyncio streams.

    A minimal client on purpose: httpx costs ~3 ms of client CPU per request here, which on a
    2-core machine shared with the server would make the load generator the bottleneck. Requests
    are pre-encoded; uvicorn answers these routes with Content-Length (no chunked bodies).
    """

    def __init__(self, host: str, port: int):
        self.host, self.port = host, port
        self.reader = self.writer = None

    async def open(self) -> None:
        self.reader, self.writer = await asyncio.open_connection(self.host, self.port)

    async def close(self) -> None:
        if self.writer is not None:
            self.writer.close()
            try:
                await self.writer.wait_closed()
            except OSError:
                pass
            self.writer = None

    async def request(self, raw: bytes) -> tuple[int, dict[str, str], bytes]:
        if self.writer is None:
            await self.open()
        self.writer.write(raw)
        head = await self.reader.readuntil(b"\r\n\r\n")
        lines = head.decode("latin-1").split("\r\n")
        status = int(lines[0].split(" ", 2)[1])
        headers = {}
        for line in lines[1:]:
            if ":" in line:
                name, value = line.split(":", 1)
                headers[name.strip().lower()] = value.strip()
        body = await self.reader.readexactly(int(headers.get("content-length", "0")))
        if headers.get("connection", "").lower() == "close":
            await self.close()
        return status, headers, body


def encode_post(host: str, port: int, path: str, body: dict) -> bytes:
    payload = json.dumps(body).encode()
    head = (f"POST {path} HTTP/1.1\r\nHost: {host}:{port}\r\nContent-Type: application/json\r\n"
            f"Content-Length: {len(payload)}\r\n\r\n")
    return head.encode() + payload


async def _client_task(host: str, port: int, record: Record, deadline: float, simulate: bool, seed: int):
    if simulate:
        requests = [("simulate", encode_post(host, port, "/v1/simulate?max_points=50", SIMULATE_BODY))]
    else:
        requests = [(kind, encode_post(host, port, path, body)) for kind, path, body in request_pool()]
    chooser = random.Random(seed)
    connection = Connection(host, port)
    try:
        while time.monotonic() < deadline:
            kind, raw = chooser.choice(requests)
            start = time.perf_counter()
            try:
                status, headers, body = await connection.request(raw)
            except (OSError, asyncio.IncompleteReadError, asyncio.LimitOverrunError, ValueError) as exc:
                record.errors.append(f"{kind}: {type(exc).__name__}: {exc}")
                await connection.close()
                continue
            record.latencies[kind].append(time.perf_counter() - start)
            record.statuses[kind][status] += 1
            if status not in ALLOWED[kind]:
                record.errors.append(f"{kind}: HTTP {status}: {body[:200]!r}")
            elif status in (429, 503):
                record.refused_retry_after.add(headers.get("retry-after", "missing"))
                await asyncio.sleep(0.2)  # a polite client backs off; the cap is still hit constantly
            elif kind == "resolve" and json.loads(body)["status"] == "failed":
                record.errors.append(f"resolve: status failed at a regular state: {body[:200]!r}")
    finally:
        await connection.close()


async def _sampler(client: httpx.AsyncClient, record: Record, deadline: float, server: LocalServer | None, t0: float):
    while time.monotonic() < deadline:
        if server is not None:
            record.rss.append((time.monotonic() - t0, server.rss_bytes()))
        try:
            text = (await client.get("/metrics")).text
            for line in text.splitlines():
                if line.startswith("stribeck_jobs_running "):
                    record.jobs_running_max = max(record.jobs_running_max, float(line.split()[1]))
        except httpx.HTTPError as exc:
            record.errors.append(f"metrics: {type(exc).__name__}")
        await asyncio.sleep(1.0)


async def run_load(url: str, duration: float, connections: int, simulators: int,
                   server: LocalServer | None = None) -> Record:
    record = Record()
    parsed = httpx.URL(url)
    async with httpx.AsyncClient(base_url=url, timeout=60.0) as sampler_client:  # the 1 Hz sampler only
        t0 = time.monotonic()
        deadline = t0 + duration
        tasks = [
            _client_task(parsed.host, parsed.port, record, deadline, simulate=i < simulators, seed=i)
            for i in range(connections)
        ]
        await asyncio.gather(_sampler(sampler_client, record, deadline, server, t0), *tasks)
    return record


def percentile_ms(values: list[float], p: float) -> float:
    return float(np.percentile(values, p) * 1e3) if values else float("nan")


def memory_summary(rss: list[tuple[float, int]], duration: float) -> dict:
    """RSS over the steady part (after WARM_UP): first and last third, and the fitted slope."""
    steady = [(t, b) for t, b in rss if t >= WARM_UP * duration]
    if len(steady) < 6:
        return {}
    third = len(steady) // 3
    first = np.mean([b for _, b in steady[:third]]) / 2**20
    last = np.mean([b for _, b in steady[-third:]]) / 2**20
    t, b = np.array(steady, dtype=float).T
    slope = np.polyfit(t, b / 2**20, 1)[0] * 60.0
    return {"first_third_mib": round(first, 1), "last_third_mib": round(last, 1),
            "slope_mib_per_min": round(float(slope), 2), "samples": len(steady)}


def summarise(record: Record, duration: float, max_jobs: int) -> dict:
    kinds = {}
    for kind, values in sorted(record.latencies.items()):
        kinds[kind] = {
            "count": len(values),
            "per_second": round(len(values) / duration, 1),
            "statuses": dict(sorted(record.statuses[kind].items())),
            "p50_ms": round(percentile_ms(values, 50), 2),
            "p95_ms": round(percentile_ms(values, 95), 2),
            "p99_ms": round(percentile_ms(values, 99), 2),
        }
    every = [v for values in record.latencies.values() for v in values]
    return {
        "duration_s": duration,
        "requests": len(every),
        "errors": len(record.errors),
        "first_errors": record.errors[:5],
        "p99_ms_all": round(percentile_ms(every, 99), 2),
        "kinds": kinds,
        "jobs_running_max": record.jobs_running_max,
        "max_jobs": max_jobs,
        "retry_after": sorted(record.refused_retry_after),
        "memory": memory_summary(record.rss, duration),
    }


def verdict(summary: dict, single_run_s: float) -> list[str]:
    """What is wrong with a run; empty when it held.

    ``single_run_s``: the wall time of one simulation alone; with the cap working no accepted
    simulation waits for more than the cap's worth of other runs, so p99 stays within a few of them.
    """
    problems = []
    if summary["errors"]:
        problems.append(f"{summary['errors']} errors, first: {summary['first_errors']}")
    if summary["jobs_running_max"] > summary["max_jobs"]:
        problems.append(f"{summary['jobs_running_max']} jobs running at once, cap {summary['max_jobs']}")
    simulate = summary["kinds"].get("simulate", {})
    if not simulate.get("statuses", {}).get(200):
        problems.append("no simulation completed")
    if not simulate.get("statuses", {}).get(429) and not simulate.get("statuses", {}).get(503):
        problems.append("the job cap was never hit: the test did not exercise it")
    if "missing" in summary["retry_after"]:
        problems.append("a 429/503 without Retry-After")
    if simulate and simulate["p99_ms"] > 1e3 * (4 * single_run_s + 2.0):
        problems.append(f"simulate p99 {simulate['p99_ms']} ms: requests are piling up")
    for kind in ("resolve", "kinematics"):
        if not summary["kinds"].get(kind, {}).get("count"):
            problems.append(f"no {kind} requests answered")
    memory = summary["memory"]
    if not memory:
        problems.append("too few RSS samples to judge memory")
    elif memory["last_third_mib"] > memory["first_third_mib"] * 1.05 + 8.0:
        problems.append(f"RSS grew from {memory['first_third_mib']} to {memory['last_third_mib']} MiB")
    return problems


def single_simulation_seconds(url: str) -> float:
    start = time.perf_counter()
    response = httpx.post(url + "/v1/simulate?max_points=50", json=SIMULATE_BODY, timeout=120)
    response.raise_for_status()
    return time.perf_counter() - start


def load_test(duration: float = 60.0, connections: int = 32, simulators: int = 4, url: str | None = None,
              max_jobs: int = 2) -> tuple[dict, list[str]]:
    """Run the whole test (starting a server unless ``url`` is given); (summary, problems)."""
    server = None
    if url is None:
        server = LocalServer({"STRIBECK_MAX_JOBS": str(max_jobs)}).start()
        url = server.url
    if not url.startswith(f"http://{HOST}:"):
        raise SystemExit(f"load tests target {HOST} only, not {url}")
    exit_code = None
    try:
        single = single_simulation_seconds(url)
        record = asyncio.run(run_load(url, duration, connections, simulators, server))
        summary = summarise(record, duration, max_jobs)
        summary["single_simulation_s"] = round(single, 3)
        summary["connections"] = connections
        traceback_logged = server is not None and "Traceback" in server.log()
    finally:
        if server is not None:
            exit_code = server.stop()
            server.log_path.unlink(missing_ok=True)
    summary["server_exit_code"] = exit_code
    problems = verdict(summary, single)
    if traceback_logged:
        problems.append("the server logged a traceback")
    return summary, problems


def _table(summary: dict) -> str:
    lines = [f"{'kind':<11}{'count':>8}{'req/s':>8}{'p50 ms':>9}{'p95 ms':>9}{'p99 ms':>9}  statuses"]
    for kind, k in summary["kinds"].items():
        lines.append(f"{kind:<11}{k['count']:>8}{k['per_second']:>8}{k['p50_ms']:>9}{k['p95_ms']:>9}{k['p99_ms']:>9}  {k['statuses']}")
    m = summary["memory"]
    lines.append(f"requests {summary['requests']} in {summary['duration_s']} s over {summary['connections']} connections, "
                 f"errors {summary['errors']}, p99 all {summary['p99_ms_all']} ms")
    lines.append(f"jobs running max {summary['jobs_running_max']:g} (cap {summary['max_jobs']}), "
                 f"one simulation alone {summary['single_simulation_s']} s")
    if m:
        lines.append(f"RSS {m['first_third_mib']} -> {m['last_third_mib']} MiB (steady part), slope {m['slope_mib_per_min']} MiB/min")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=60.0, help="seconds of load (default 60)")
    parser.add_argument("--connections", type=int, default=32, help="concurrent connections (default 32)")
    parser.add_argument("--simulators", type=int, default=4, help="connections sending simulations (default 4)")
    parser.add_argument("--url", help=f"an already running server on {HOST} (default: start one)")
    parser.add_argument("--max-jobs", type=int, default=2, help="job cap of the started server (default 2)")
    parser.add_argument("--json", type=Path, help="also write the summary as JSON")
    args = parser.parse_args(argv)
    summary, problems = load_test(args.duration, args.connections, args.simulators, args.url, args.max_jobs)
    print(_table(summary))
    if args.json:
        args.json.write_text(json.dumps({**summary, "problems": problems}, indent=2))
    for problem in problems:
        print("PROBLEM:", problem)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
