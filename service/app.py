"""The ASGI application: ``service.app:app``, built by :func:`create_app`.

Start-up builds every robot model once (Pinocchio), the metrics registry, the request pool and the
job queue (its drivers start with the lifespan and resume unfinished jobs); routes
only read them from ``app.state``; the start-up also solves one tiny problem with every resolver
and QP backend (their first-call set-up must not land on a client). Cross-cutting concerns live
here, once, as pure ASGI middleware: metrics, admission (request deadline 408, body size limit
413, connection and in-flight bounds 503), CORS (off unless configured), API key on /v1 and its
rate limit; plus the RFC 9457 error handlers. Every route is an ordinary FastAPI route, and
``/docs``, ``/redoc`` and the ``/ui`` dashboard are served with their assets from the installed
packages (no CDN).
"""

from __future__ import annotations

import signal
import sys
import threading
from contextlib import asynccontextmanager

from fastapi import FastAPI
from fastapi.middleware.cors import CORSMiddleware

from . import docs, problems
from .admission import AdmissionMiddleware
from .body import add_body_schemas
from .connections import ConnectionGuard, fit_descriptor_limit
from .job_queue import JobQueue
from .jobs import JobPool
from .metrics import MetricsMiddleware, ServiceMetrics
from .ratelimit import RateLimiter, RateLimitMiddleware
from .readiness import check_resolvers
from .resolvers import check_bindings
from .robots import RobotRegistry
from .routers import health, kinematics, resolve, robots, stream, ui
from .security import OPENAPI_SECURITY, ApiKeyMiddleware, key_identities
from .settings import Settings
from .streams import StreamHub

API_DESCRIPTION = """\
Velocity-level redundancy resolution for a free-floating space manipulator that keeps joints out
of the Stribeck (stick-slip) band (Peng et al., *Low Speed Motion Optimization of Space Manipulator
Based on Gradient Projection Method*).

Units are SI (rad, rad/s, m, N m). The end-effector twist is [v; omega] in the inertial frame;
quaternions are [x, y, z, w]. Errors are RFC 9457 problem details naming the offending field.
When the server has an API key, every /v1 route needs `Authorization: Bearer <key>` or
`X-API-Key: <key>`.
"""


def _cancel_jobs_on_sigterm(jobs: JobPool):
    """Chain a SIGTERM handler that stops running jobs, in front of uvicorn's graceful shutdown.

    uvicorn installs its handler before the lifespan starts; ours marks the pool as shutting down
    (running simulations stop at their next step and answer 503, new jobs are refused) and then
    calls uvicorn's, which drains connections. Returns a function restoring the previous handler.
    """
    if threading.current_thread() is not threading.main_thread():
        return lambda: None
    previous = signal.getsignal(signal.SIGTERM)

    def handler(signum, frame):
        jobs.shutting_down.set()
        if callable(previous):
            previous(signum, frame)

    signal.signal(signal.SIGTERM, handler)

    def restore():
        if signal.getsignal(signal.SIGTERM) is handler:
            signal.signal(signal.SIGTERM, previous)

    return restore


@asynccontextmanager
async def _lifespan(app: FastAPI):
    # Job threads (simulate, compare, batch) hold the GIL for up to one switch interval at a time;
    # the default 5 ms would add ~5 ms to every resolve while a simulation runs.
    sys.setswitchinterval(app.state.settings.switch_interval_seconds)
    registry = app.state.robots
    check_resolvers(registry.get(registry.default))  # warm-up: backend set-up costs land here, not on a client
    restore = _cancel_jobs_on_sigterm(app.state.jobs)
    app.state.job_queue.start()  # resumes jobs a stopped server left unfinished
    try:
        yield
    finally:
        app.state.jobs.shutting_down.set()
        app.state.job_queue.stop()  # running jobs go back to the queue (a sweep with its finished runs)
        restore()
        app.state.metrics.process_exit()


def create_app(settings: Settings | None = None) -> FastAPI:
    settings = settings or Settings()
    check_bindings()  # every resolver has its numeric and its wire half
    app = FastAPI(
        title="stribeck",
        version="0.1.0",
        description=API_DESCRIPTION,
        lifespan=_lifespan,
        docs_url=None,  # service.docs serves both pages, with local assets
        redoc_url=None,
        # operationId = the route function's name: generated clients get resolve_one(), simulate_run(), ...
        generate_unique_id_function=lambda route: route.name,
    )
    guard = _build_state(app, settings)
    problems.install(app)
    _include_routes(app)
    _add_middleware(app, settings, guard)
    _openapi_with_body_schemas(app)
    return app


def _build_state(app: FastAPI, settings: Settings) -> ConnectionGuard:
    """What the routes read from ``app.state``: settings, metrics, robots, job pool and queue, API
    keys and their rate limiter, stream sessions. Returns the served process's connection guard."""
    metrics = ServiceMetrics()
    app.state.settings = settings
    app.state.metrics = metrics
    app.state.robots = RobotRegistry("paper_arm", settings.robot_files)
    app.state.jobs = JobPool(settings.max_jobs, settings.retry_after_seconds, settings.job_timeout_seconds, metrics)
    app.state.job_queue = JobQueue(settings, app.state.jobs)
    app.state.api_keys = tuple(key.encode("utf-8", "surrogateescape") for key in settings.api_key_values())
    app.state.rate_limiter = None
    if app.state.api_keys and settings.rate_limit_per_second is not None:
        app.state.rate_limiter = RateLimiter(settings.rate_limit_per_second, settings.rate_limit_burst,
                                             metrics.count_rate_limited)
    app.state.streams = StreamHub(settings.max_streams, settings.stream_idle_seconds, settings.retry_after_seconds)
    app.state.api_key_identities = key_identities(app.state.api_keys)  # the owners of jobs
    # The served process's connections (service.connections) report to this app's metrics.
    guard = ConnectionGuard.active = ConnectionGuard(
        settings.request_timeout_seconds, fit_descriptor_limit(settings.max_connections),
        settings.retry_after_seconds, metrics.count_timeout, metrics.count_refused,
        settings.max_header_bytes, settings.max_header_count,
    )
    return guard


def _include_routes(app: FastAPI) -> None:
    """Every router, the docs pages and the dashboard."""
    # With a key, the /v1 routes declare it, so the OpenAPI document shows it; ApiKeyMiddleware
    # checks it (before routing: unknown /v1 paths need it too, and reveal nothing).
    v1 = OPENAPI_SECURITY if app.state.api_keys else []
    # Resolve first: routes are matched in order and it is the hot path.
    app.include_router(resolve.router, dependencies=v1)
    app.include_router(stream.router)  # the key is checked on the upgrade, by ApiKeyMiddleware
    app.include_router(kinematics.router, dependencies=v1)
    app.include_router(health.router)
    app.include_router(robots.router, dependencies=v1)
    _include_simulation(app, v1)
    docs.install(app)
    ui.install(app)  # the dashboard at /ui: a static page over this API


def _add_middleware(app: FastAPI, settings: Settings, guard: ConnectionGuard) -> None:
    """The cross-cutting layers, each once.

    add_middleware wraps what is there: the last added runs first. Order on the way in:
    metrics -> admission (connection bound, whole body within the deadline and the size limit,
    in-flight bound: service.admission) -> CORS (answers preflights) -> API key -> rate limit per
    key -> routes.
    """
    if app.state.api_keys:
        if app.state.rate_limiter is not None:
            app.add_middleware(RateLimitMiddleware, limiter=app.state.rate_limiter)
        app.add_middleware(ApiKeyMiddleware, api_keys=app.state.api_keys)
    if settings.cors_origins:
        app.add_middleware(
            CORSMiddleware,
            allow_origins=settings.cors_origins,
            allow_methods=["GET", "POST"],
            allow_headers=["Authorization", "X-API-Key", "Content-Type", "Accept"],
        )
    app.add_middleware(AdmissionMiddleware, guard=guard, max_body_bytes=settings.max_body_bytes,
                       max_requests_in_flight=settings.max_requests_in_flight)
    app.add_middleware(MetricsMiddleware, metrics=app.state.metrics)


def _include_simulation(app: FastAPI, dependencies: list) -> None:
    try:
        from .plans import PlanJobs
        from .routers import jobs, plans, simulation, sweeps
        from .simulation_runs import SimulationJobs
        from .sweeps import SweepManager
    except ModuleNotFoundError as exc:  # the simulator's own dependencies are not part of this install
        if (exc.name or "").split(".")[0] in ("solvers", "schemas", "service"):
            raise  # a broken import of the project itself must not hide the routes
        return
    app.include_router(simulation.router, dependencies=dependencies)
    app.state.simulation_jobs = SimulationJobs(app.state, app.state.job_queue)
    app.include_router(jobs.router, dependencies=dependencies)
    app.state.plan_jobs = PlanJobs(app.state, app.state.job_queue)
    app.include_router(plans.router, dependencies=dependencies)
    app.state.sweeps = SweepManager(app.state.settings, app.state.robots, app.state.job_queue)
    app.include_router(sweeps.router, dependencies=dependencies)


def _openapi_with_body_schemas(app: FastAPI) -> None:
    """FastAPI's document, plus the schemas of the request bodies :mod:`service.body` parses (the
    routes name them in ``openapi_extra``; FastAPI does not see a body it does not parse)."""
    generate = app.openapi

    def openapi():
        if app.openapi_schema is None:
            schema = generate()
            add_body_schemas(schema)
            app.openapi_schema = schema
        return app.openapi_schema

    app.openapi = openapi


app = create_app()
