"""Prometheus metrics: requests by endpoint and status, latency, resolver solve time and fallbacks,
and what was shed (request timeouts, refused connections, rate-limited requests).

Each app has its own registry (several apps can live in one process, as in the tests).

Several worker processes (``stribeck serve --workers N``) share one listening socket, so a scrape
reaches whichever worker accepts it. Their metrics are therefore kept in prometheus_client's
multiprocess mode: when ``PROMETHEUS_MULTIPROC_DIR`` is set (``stribeck serve`` sets it to a fresh
temporary directory for N > 1 and removes it at exit), every worker writes its values to files
there, and ``/metrics`` on any worker sums all of them. The running-jobs gauge sums the workers
that are running; a worker killed without a clean shutdown leaves its last value in the sum
until ``serve`` restarts (uvicorn's supervisor has no hook to clear it). A resolve request's
metric updates cost ~7 us more file-backed than in memory (10.0 against 3.1 us in a loop), so
with one worker the values stay in memory.
"""

from __future__ import annotations

import os
import time

from prometheus_client import CONTENT_TYPE_LATEST, CollectorRegistry, Counter, Gauge, Histogram, generate_latest
from prometheus_client import multiprocess
from prometheus_client import values as prometheus_values
from starlette.types import ASGIApp, Message, Receive, Scope, Send

#: prometheus_client's own switch: the directory shared by the worker processes' metric files.
MULTIPROCESS_DIR_ENV = "PROMETHEUS_MULTIPROC_DIR"

# Request latencies from ~50 us (a resolve) to a minute (a long simulation).
_LATENCY_BUCKETS = (5e-5, 1e-4, 2e-4, 4e-4, 8e-4, 1.6e-3, 5e-3, 2e-2, 0.1, 0.5, 2.0, 10.0, 60.0)
_SOLVE_BUCKETS = (1e-5, 2.5e-5, 5e-5, 1e-4, 2.5e-4, 5e-4, 1e-3, 5e-3, 2e-2, 0.1)


class ServiceMetrics:
    def __init__(self) -> None:
        self.registry = CollectorRegistry(auto_describe=True)
        self.requests = Counter(
            "stribeck_http_requests", "HTTP requests by route template, method and status.",
            ("endpoint", "method", "status"), registry=self.registry,
        )
        self.latency = Histogram(
            "stribeck_http_request_duration_seconds", "HTTP request latency by route template.",
            ("endpoint",), buckets=_LATENCY_BUCKETS, registry=self.registry,
        )
        self.solve_time = Histogram(
            "stribeck_resolver_solve_seconds", "Resolver wall time per resolve (J* excluded).",
            ("resolver",), buckets=_SOLVE_BUCKETS, registry=self.registry,
        )
        self.resolutions = Counter(
            "stribeck_resolutions", "Resolutions by resolver and status.", ("resolver", "status"),
            registry=self.registry,
        )
        self.fallbacks = Counter(
            "stribeck_resolver_fallbacks", "QP backend fallbacks taken.", ("resolver",), registry=self.registry,
        )
        # livesum: across workers, the jobs of live processes only (a dead worker runs none).
        self.jobs_running = Gauge("stribeck_jobs_running", "CPU-heavy jobs running.", registry=self.registry,
                                  multiprocess_mode="livesum")
        self.jobs_rejected = Counter(
            "stribeck_jobs_rejected", "CPU-heavy jobs refused (429/503).", ("kind",), registry=self.registry,
        )
        # What was shed: an operator sees an attack or a broken client here. Every phase and reason
        # is created at 0, so a dashboard finds the series before the first event.
        self.request_timeouts = Counter(
            "stribeck_request_timeouts", "Requests not received completely in time (408), by the phase cut short.",
            ("phase",), registry=self.registry,
        )
        self.connections_refused = Counter(
            "stribeck_connections_refused", "Connections or requests refused with 503 (or closed unanswered above "
            "the hard bound), by the bound hit.", ("reason",), registry=self.registry,
        )
        self.rate_limited = Counter(
            "stribeck_rate_limited", "Requests refused with 429 by the per-API-key rate limit.", registry=self.registry,
        )
        for phase in ("headers", "body"):
            self.request_timeouts.labels(phase)
        for reason in ("connections", "requests"):
            self.connections_refused.labels(reason)

        # labels() takes a lock and builds a key each call; the label sets are few and fixed, so
        # the children are looked up once and kept (this is on every request's path).
        self._children: dict[tuple, object] = {}
        self._resolution_children: dict[tuple[str, str], tuple] = {}
        # prometheus_client chose file-backed values when it was first imported, if the variable was
        # set then; only in that case are there files to read (a variable set later changes nothing).
        # An empty variable counts as set for prometheus_client, which then writes its files into
        # the current directory: read them from there rather than fail every scrape.
        file_backed = prometheus_values.ValueClass is not prometheus_values.MutexValue
        self.multiprocess_dir = (os.environ.get(MULTIPROCESS_DIR_ENV) or os.curdir) if file_backed else None

    def child(self, metric, *labels: str):
        key = (id(metric), *labels)
        found = self._children.get(key)
        if found is None:
            found = self._children[key] = metric.labels(*labels)
        return found

    def record_resolution(self, resolver: str, status: str, solve_time_us: float, fallbacks: int) -> None:
        # One lookup for both children of this (resolver, status): every resolve comes here. The
        # fallback child is made on the first fallback only (no zero series before one happens).
        children = self._resolution_children.get((resolver, status))
        if children is None:
            children = self._resolution_children[(resolver, status)] = (
                self.child(self.solve_time, resolver), self.child(self.resolutions, resolver, status),
            )
        children[0].observe(solve_time_us * 1e-6)
        children[1].inc()
        if fallbacks:
            self.child(self.fallbacks, resolver).inc(fallbacks)

    def count_timeout(self, phase: str) -> None:
        self.child(self.request_timeouts, phase).inc()

    def count_refused(self, reason: str) -> None:
        self.child(self.connections_refused, reason).inc()

    def count_rate_limited(self) -> None:
        self.rate_limited.inc()

    def exposition(self) -> tuple[bytes, str]:
        """The text exposition: this process's registry, or every worker's files in multiprocess mode."""
        if self.multiprocess_dir is None:
            return generate_latest(self.registry), CONTENT_TYPE_LATEST
        registry = CollectorRegistry()
        multiprocess.MultiProcessCollector(registry, path=self.multiprocess_dir)
        return generate_latest(registry), CONTENT_TYPE_LATEST

    def process_exit(self) -> None:
        """At a worker's shutdown: drop its live-gauge files, so the gauge no longer counts it."""
        if self.multiprocess_dir is not None:
            multiprocess.mark_process_dead(os.getpid(), self.multiprocess_dir)


class MetricsMiddleware:
    """Pure ASGI middleware (no per-request task or body buffering) timing every HTTP request."""

    def __init__(self, app: ASGIApp, metrics: ServiceMetrics) -> None:
        self.app = app
        self.metrics = metrics

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        start = time.perf_counter()
        status = 500

        async def send_wrapper(message: Message) -> None:
            nonlocal status
            if message["type"] == "http.response.start":
                status = message["status"]
            await send(message)

        try:
            await self.app(scope, receive, send_wrapper)
        finally:
            route = scope.get("route")
            # Route templates, never raw paths: bounded label cardinality.
            endpoint = getattr(route, "path", None) or "unmatched"
            metrics = self.metrics
            metrics.child(metrics.requests, endpoint, scope["method"], str(status)).inc()
            metrics.child(metrics.latency, endpoint).observe(time.perf_counter() - start)
