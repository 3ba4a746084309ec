"""POST /v1/simulate and /v1/compare: scenario runs in the bounded request pool, answered as JSON,
CSV or PNG. The runs themselves are :mod:`service.simulation_runs` (shared with the queued forms)."""

from __future__ import annotations

from typing import Literal

from fastapi import APIRouter, Query, Request
from starlette.responses import Response

from schemas.simulation import CompareRequest, CompareResponse, SimulateRequest, SimulateResponse

from ..body import json_body, parse_body
from ..extras import require
from ..problems import problem_responses
from ..responses import json_response
from ..simulation_runs import (
    COMPARE_MAX_POINTS_DESCRIPTION,
    COMPARE_SERIES_DESCRIPTION,
    DEFAULT_MAX_POINTS,
    prepare_compare,
    prepare_simulate,
    with_series,
)

router = APIRouter(prefix="/v1", tags=["simulation"], responses=problem_responses(400, 401, 413, 415, 422, 429, 503))

Format = Literal["json", "csv", "png"]
_MEDIA = {"json": "application/json", "csv": "text/csv", "png": "image/png"}


def _negotiate(request: Request, requested: str | None, allowed: tuple[str, ...]) -> str:
    """?format= wins; otherwise the first allowed media type named in Accept; otherwise JSON."""
    if requested is not None:
        return requested
    accept = request.headers.get("accept", "")
    for kind in allowed:
        if _MEDIA[kind] in accept:
            return kind
    return "json"


@router.post(
    "/simulate",
    response_model=SimulateResponse,
    summary="Simulate a scenario with one resolver (paper section 4 by default)",
    responses={200: {"content": {"text/csv": {}, "image/png": {}},
                     "description": "JSON summary and series, or the series as CSV, or a PNG figure"},
               **problem_responses(501)},  # PNG on a server without the plots extra (matplotlib)
    openapi_extra=json_body(SimulateRequest),
)
async def simulate_run(
    request: Request,
    format: Format | None = Query(None, description="json | csv | png; default from Accept, else json."),
    max_points: int = Query(
        DEFAULT_MAX_POINTS, ge=2,
        description="Series decimated to about this many samples (JSON, CSV). 422 when the run would keep "
        "more than the server's STRIBECK_MAX_SERIES_POINTS (20000 by default).",
    ),
) -> Response:
    body = await parse_body(request, SimulateRequest)
    kind = _negotiate(request, format, ("json", "csv", "png"))
    if kind == "png":
        require("plots", field="format")
    run = prepare_simulate(request.app.state, body, kind, max_points)
    payload = await _job(request, "simulate", run)
    if kind == "json":
        return json_response(payload)
    headers = {"Content-Disposition": f'attachment; filename="simulation-{body.resolver}.{kind}"'}
    return Response(payload, media_type=_MEDIA[kind], headers=headers)


@router.post(
    "/compare",
    response_model=CompareResponse,
    summary="Run one scenario with several resolvers; summaries in order, or a side-by-side PNG",
    responses={200: {"content": {"image/png": {}}, "description": "Summaries (JSON) or a compare figure (PNG)"},
               **problem_responses(501)},  # PNG on a server without the plots extra (matplotlib)
    openapi_extra=json_body(CompareRequest),
)
async def compare_runs(
    request: Request,
    format: Literal["json", "png"] | None = Query(None, description="json | png; default from Accept, else json."),
    series: bool = Query(False, description=COMPARE_SERIES_DESCRIPTION),
    max_points: int = Query(DEFAULT_MAX_POINTS, ge=2, description=COMPARE_MAX_POINTS_DESCRIPTION),
) -> Response:
    body = await parse_body(request, CompareRequest)
    kind = _negotiate(request, format, ("json", "png"))
    if kind == "png":
        require("plots", field="format")
    run = with_series(request.app.state, prepare_compare(request.app.state, body, kind), max_points if series else None)
    payload = await _job(request, "compare", run)
    if kind == "png":
        return Response(payload, media_type="image/png", headers={"Content-Disposition": 'attachment; filename="compare.png"'})
    return json_response(payload)


async def _job(request: Request, kind: str, run):
    """Run a simulation in the bounded pool (429 when full, 503 when stopped early)."""
    return await request.app.state.jobs.run(kind, run, request)
