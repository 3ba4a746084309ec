"""Liveness, readiness and metrics: open even when an API key is configured (an orchestrator's
probes carry no key; none of them reveals more than versions, robot and resolver names and counts,
and /readyz reuses its check for READINESS_TTL_SECONDS, so a flood of probes costs nothing)."""

from __future__ import annotations

import functools
import importlib
from importlib import metadata

from fastapi import APIRouter, Request
from starlette.responses import Response

from schemas.health import Health, Readiness

from ..readiness import CachedReadiness
from ..responses import json_response

router = APIRouter(tags=["health"])
_READINESS = CachedReadiness()

#: Compiled extension modules the service depends on; importing them proves the install works.
COMPILED_MODULES = ("solvers._native", "solvers._kinematics", "pinocchio", "proxsuite", "osqp", "daqp")


@router.get("/healthz", response_model=Health, summary="Liveness: the compiled modules import")
async def healthz() -> Response:
    return json_response({"status": "ok", "modules": _compiled_module_versions()})


@functools.cache
def _compiled_module_versions() -> dict[str, str]:
    """Import each compiled module (an ImportError fails the probe); cached once they all import."""
    modules = {}
    for name in COMPILED_MODULES:
        module = importlib.import_module(name)
        modules[name] = str(getattr(module, "__version__", None) or _distribution_version(name))
    return modules


def _distribution_version(module_name: str) -> str:
    try:
        return metadata.version({"pinocchio": "pin", "solvers._native": "stribeck", "solvers._kinematics": "stribeck"}.get(module_name, module_name))
    except metadata.PackageNotFoundError:
        return "unknown"


@router.get(
    "/readyz", response_model=Readiness, summary="Readiness: models loaded, every resolver and QP backend answers a tiny problem",
    responses={503: {"model": Readiness, "description": "Not ready"}},
)
async def readyz(request: Request) -> Response:
    registry = request.app.state.robots
    model = registry.get(registry.default)
    resolvers = _READINESS.check(model)
    ready = all(v == "ok" for v in resolvers.values())
    body = {"status": "ready" if ready else "not ready", "robots": registry.names(), "resolvers": resolvers}
    return json_response(body, status_code=200 if ready else 503)


@router.get("/metrics", summary="Prometheus metrics", response_class=Response,
            responses={200: {"content": {"text/plain": {}}, "description": "Prometheus text format"}})
async def metrics(request: Request) -> Response:
    body, content_type = request.app.state.metrics.exposition()
    return Response(body, media_type=content_type)
