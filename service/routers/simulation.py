"""POST /v1/simulate and /v1/compare: scenario runs as bounded jobs, answered as JSON, CSV or PNG."""

from __future__ import annotations

import io
from typing import Literal

from fastapi import APIRouter, Query, Request
from starlette.responses import Response

from schemas.simulation import CompareRequest, CompareResponse, SimulateRequest, SimulateResponse
from solvers.simulation import ScenarioError, compare, simulate

from ..body import json_body, parse_body
from ..problems import ServiceError, problem_responses
from ..responses import json_response
from ..translate import compare_labels, resolver_for, scenario_for, scenario_problem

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


def _check_size(request: Request, scenario) -> None:
    limit = request.app.state.settings.max_simulation_steps
    if scenario.steps > limit:
        raise ServiceError(
            422, f"duration / control_period = {scenario.steps} steps exceeds this server's limit of {limit}",
            field="control_period", code="run_too_large",
        )


def _check_points(request: Request, scenario, max_points: int) -> None:
    """422 when the JSON/CSV series would keep more samples than ``max_series_points``.

    The series is built in memory (~1.5 kB of JSON per sample, ~10x that at peak), so what is bounded
    is the number of samples kept: min(max_points, steps + 1). A short run asked for a large
    max_points keeps only its own samples and is not refused.
    """
    limit = request.app.state.settings.max_series_points
    if min(max_points, scenario.steps + 1) > limit:
        raise ServiceError(
            422, f"max_points = {max_points} would keep {min(max_points, scenario.steps + 1)} samples of this run, "
            f"above this server's limit of {limit}", field="max_points", code="too_many_points",
        )


@router.post(
    "/simulate",
    response_model=SimulateResponse,
    summary="Simulate a scenario with one resolver (paper section 4 by default)",
    responses={200: {"content": {"text/csv": {}, "image/png": {}},
                     "description": "JSON summary and series, or the series as CSV, or a PNG figure"}},
    openapi_extra=json_body(SimulateRequest),
)
async def simulate_run(
    request: Request,
    format: Format | None = Query(None, description="json | csv | png; default from Accept, else json."),
    max_points: int = Query(
        2000, ge=2,
        description="Series decimated to about this many samples (JSON, CSV). 422 when the run would keep "
        "more than the server's STRIBECK_MAX_SERIES_POINTS (20000 by default).",
    ),
) -> Response:
    body = await parse_body(request, SimulateRequest)
    kind = _negotiate(request, format, ("json", "csv", "png"))
    model = request.app.state.robots.get(body.robot)
    scenario = scenario_for(model, body)
    _check_size(request, scenario)
    if kind != "png":  # a figure is drawn from the full series and ignores max_points
        _check_points(request, scenario, max_points)
    resolver = resolver_for(body)

    def job(should_stop):
        try:
            result = simulate(model, scenario, resolver, should_stop=should_stop)
        except ScenarioError as exc:
            raise scenario_problem(exc) from None
        if kind == "png":
            out = io.BytesIO()
            from ..plots import plot_run  # matplotlib costs ~0.4 s at start-up

            plot_run(result, out)
            return out.getvalue()
        if kind == "csv":
            out = io.StringIO()
            result.decimate(max_points).to_csv(out)
            return out.getvalue().encode()
        return result.to_json_dict(max_points)

    payload = await _job(request, "simulate", job)
    if kind == "json":
        return json_response(payload)
    headers = {"Content-Disposition": f'attachment; filename="simulation-{body.resolver}.{kind}"'}
    return Response(payload, media_type=_MEDIA[kind], headers=headers)


@router.post(
    "/compare",
    response_model=CompareResponse,
    summary="Run one scenario with several resolvers; summaries in order, or a side-by-side PNG",
    responses={200: {"content": {"image/png": {}}, "description": "Summaries (JSON) or a compare figure (PNG)"}},
    openapi_extra=json_body(CompareRequest),
)
async def compare_runs(
    request: Request,
    format: Literal["json", "png"] | None = Query(None, description="json | png; default from Accept, else json."),
) -> Response:
    body = await parse_body(request, CompareRequest)
    kind = _negotiate(request, format, ("json", "png"))
    if len(body.resolvers) > request.app.state.settings.max_compare_resolvers:
        limit = request.app.state.settings.max_compare_resolvers
        raise ServiceError(422, f"at most {limit} resolvers per compare on this server", field="resolvers",
                           code="too_many_resolvers")
    model = request.app.state.robots.get(body.robot)
    scenario = scenario_for(model, body)
    _check_size(request, scenario)
    resolvers = [resolver_for(entry, f"resolvers[{i}].") for i, entry in enumerate(body.resolvers)]
    labels = compare_labels(body.resolvers)

    def job(should_stop):
        results = compare(model, scenario, resolvers, should_stop=should_stop)
        if kind == "png":
            out = io.BytesIO()
            from ..plots import plot_compare  # lazy, as above

            plot_compare(results, out, labels=labels)
            return out.getvalue()
        return {
            "scenario": scenario.to_dict(),
            "results": [{"label": label, "resolver": r.resolver, "summary": r.summary} for label, r in zip(labels, results)],
        }

    payload = await _job(request, "compare", job)
    if kind == "png":
        return Response(payload, media_type="image/png", headers={"Content-Disposition": 'attachment; filename="compare.png"'})
    return json_response(payload)


async def _job(request: Request, kind: str, job):
    """Run a simulation job in the bounded pool (429 when full, 503 when stopped early)."""
    return await request.app.state.jobs.run(kind, job, request)
