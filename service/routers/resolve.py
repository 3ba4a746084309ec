"""POST /v1/resolve (one state, answered on the event loop: ~0.1 ms) and /v1/resolve/batch (a job)."""

from __future__ import annotations

from fastapi import APIRouter, Request
from starlette.responses import Response

from schemas.resolve import BatchRequest, BatchResponse, ResolveRequest, ResolveResponse

from ..body import json_body, parse_body
from ..problems import problem_responses
from ..responses import json_response
from ..translate import fallback_count, result_to_wire, run_resolve, stribeck_velocity_of

class BatchCancelled(Exception):
    """Raised by a batch job once ``should_stop`` is true; the job pool turns it into its 503."""


router = APIRouter(prefix="/v1/resolve", tags=["resolve"], responses=problem_responses(400, 401, 413, 415, 422))


def _resolve_one(app_state, body: ResolveRequest, field_prefix: str = "") -> dict:
    model = app_state.robots.get(body.robot)
    result = run_resolve(model, body, field_prefix, app_state.settings.resolve_qp_time_limit_seconds)
    d = result.diagnostics
    app_state.metrics.record_resolution(result.resolver, str(result.status), d.solve_time_us, fallback_count(result.details))
    return result_to_wire(result, stribeck_velocity_of(model, body.stribeck_velocity))


@router.post(
    "",
    response_model=ResolveResponse,
    summary="Resolve joint velocities for one state and end-effector twist",
    description="Solves J* theta_dot = x_dot (paper eq. 4) with the chosen resolver. A solver failure "
    "is status 'failed' with all-zero dq (HTTP 200), never an HTTP error.",
    openapi_extra=json_body(ResolveRequest),
)
async def resolve_one(request: Request) -> Response:
    body = await parse_body(request, ResolveRequest)
    # Short and bounded (one 6 x n SVD, or a small QP): running it inline is cheaper than a thread hop.
    return json_response(_resolve_one(request.app.state, body))


@router.post(
    "/batch",
    response_model=BatchResponse,
    summary="Resolve many states in one round trip, answered in order",
    responses=problem_responses(429, 503),
    openapi_extra=json_body(BatchRequest),
)
async def resolve_batch(request: Request) -> Response:
    body = await parse_body(request, BatchRequest)
    state = request.app.state

    def job(should_stop) -> list[dict]:
        results = []
        for i, item in enumerate(body.requests):
            # Checked between items (one item is at most one bounded QP): the pool answers 503 for
            # a deadline or SIGTERM, and drops the work of a client that went away.
            if should_stop():
                raise BatchCancelled(f"stopped before requests[{i}]")
            results.append(_resolve_one(state, item, f"requests[{i}]."))
        return results

    results = await state.jobs.run("batch", job, request)
    return json_response({"results": results})
