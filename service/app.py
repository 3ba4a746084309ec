"""The ASGI application: ``service.app:app``, built by :func:`create_app`.

Start-up builds every robot model once (Pinocchio), the metrics registry and the job pool; routes
only read them from ``app.state``; the start-up also solves one tiny problem with every resolver
and QP backend (their first-call set-up must not land on a client). Cross-cutting concerns live
here, once, as pure ASGI middleware: metrics, body size limit (413), CORS (off unless configured),
API key on /v1; plus the RFC 9457 error handlers.
"""

from __future__ import annotations

import signal
import sys
import threading
from contextlib import asynccontextmanager

from fastapi import FastAPI
from fastapi.middleware.cors import CORSMiddleware

from schemas.problems import Problem

from . import problems
from .jobs import JobPool
from .limits import BodyLimitMiddleware
from .metrics import MetricsMiddleware, ServiceMetrics
from .readiness import check_resolvers
from .resolvers import check_bindings
from .robots import RobotRegistry
from .routers import health, kinematics, resolve, robots
from .body import BODY_MODELS
from .fastpath import DirectRouteMiddleware
from .security import ApiKeyMiddleware, add_security_to_openapi
from .settings import Settings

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
    try:
        yield
    finally:
        app.state.jobs.shutting_down.set()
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
        # operationId = the route function's name: generated clients get resolve_one(), simulate_run(), ...
        generate_unique_id_function=lambda route: route.name,
    )
    metrics = ServiceMetrics()
    app.state.settings = settings
    app.state.metrics = metrics
    app.state.robots = RobotRegistry("paper_arm", settings.robot_files)
    app.state.jobs = JobPool(settings.max_jobs, settings.retry_after_seconds, settings.job_timeout_seconds, metrics)
    key = settings.api_key_value()
    app.state.api_key = key.encode("utf-8", "surrogateescape") if key else None

    problems.install(app)
    # Resolve first: routes are matched in order and it is the hot path.
    app.include_router(resolve.router)
    app.include_router(kinematics.router)
    app.include_router(health.router)
    app.include_router(robots.router)
    _include_simulation(app)

    # add_middleware wraps what is there: the last added runs first. Order on the way in:
    # metrics -> body limit -> CORS (answers preflights) -> API key -> POST /v1/resolve and GET /healthz
    # direct (service.fastpath) -> routes.
    app.add_middleware(DirectRouteMiddleware, routes=(resolve.RESOLVE_ROUTE, health.HEALTHZ_ROUTE))
    if app.state.api_key is not None:
        app.add_middleware(ApiKeyMiddleware, api_key=app.state.api_key)
    if settings.cors_origins:
        app.add_middleware(
            CORSMiddleware,
            allow_origins=settings.cors_origins,
            allow_methods=["GET", "POST"],
            allow_headers=["Authorization", "X-API-Key", "Content-Type", "Accept"],
        )
    app.add_middleware(BodyLimitMiddleware, max_body_bytes=settings.max_body_bytes)
    app.add_middleware(MetricsMiddleware, metrics=metrics)
    _customise_openapi(app)
    return app


def _include_simulation(app: FastAPI) -> None:
    try:
        from .routers import simulation
    except ImportError:  # the simulator is not part of this install
        return
    app.include_router(simulation.router)


def _customise_openapi(app: FastAPI) -> None:
    """Add what FastAPI cannot see: request-body schemas parsed by :mod:`service.body`, the Problem
    schema of problem+json responses, and the API key (required on /v1 when configured)."""
    original = app.openapi

    def openapi():
        if app.openapi_schema is None:
            schema = original()
            components = schema.setdefault("components", {}).setdefault("schemas", {})
            for model in (Problem, *BODY_MODELS.values()):
                model_schema = model.model_json_schema(ref_template="#/components/schemas/{model}")
                for name, sub in model_schema.pop("$defs", {}).items():
                    components.setdefault(name, sub)
                components.setdefault(model.__name__, model_schema)
            if app.state.api_key is not None:
                add_security_to_openapi(schema)
            app.openapi_schema = schema
        return app.openapi_schema

    app.openapi = openapi


app = create_app()
