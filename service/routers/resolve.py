"""POST /v1/resolve (one state, answered on the event loop: ~0.1 ms) and /v1/resolve/batch (a job)."""

from __future__ import annotations

from fastapi import APIRouter, Request
from starlette.responses import Response

from schemas.resolve import BatchRequest, BatchResponse, ResolveRequest, ResolveResponse, StepStateFields
from solvers.resolvers import ResolveResult

from ..body import json_body, parse_body
from ..metrics import ServiceMetrics
from ..problems import problem_responses
from ..responses import json_response
from ..translate import (StepSetup, fallback_count, resolve_state, result_to_wire, run_resolve, step_setup,
                         stribeck_velocity_of)


class BatchCancelled(Exception):
    """Raised by a batch job once ``should_stop`` is true; the job pool turns it into its 503."""


router = APIRouter(prefix="/v1/resolve", tags=["resolve"], responses=problem_responses(400, 401, 413, 415, 422))


def _answer(metrics: ServiceMetrics, result: ResolveResult, stribeck_velocity: float | list[float]) -> dict:
    """A resolve's wire answer, its resolution counted in the metrics (every resolve, single or
    batch entry, is counted once)."""
    d = result.diagnostics
    metrics.record_resolution(result.resolver, str(result.status), d.solve_time_us, fallback_count(result.details))
    return result_to_wire(result, stribeck_velocity)


def _resolve_one(app_state, body: ResolveRequest) -> dict:
    """/v1/resolve's answer: one request has no setup to share, so it is built and used at once."""
    model = app_state.robots.get(body.robot)
    result = run_resolve(model, body, "", app_state.settings.resolve_qp_time_limit_seconds)
    return _answer(app_state.metrics, result, stribeck_velocity_of(model, body.stribeck_velocity))


def setup_key(request) -> tuple:
    """A hashable key of everything but the state in a resolve request (robot, resolver and its
    parameter block, v_s, limits, control period, gain): requests with equal keys have identical
    setups. Every field outside :class:`~schemas.resolve.StepStateFields` takes part, so a field
    added to the request later keeps requests that differ in it apart; JSON writes floats exactly,
    so 0.0 and -0.0 (equal in Python, different numbers to a solver) stay apart too."""
    return type(request), request.model_dump_json(exclude=_STATE_FIELDS)


#: The fields of a request that are its state, not its setup (what :func:`setup_key` leaves out).
_STATE_FIELDS = set(StepStateFields.model_fields)


def resolve_entries(app_state, requests: list, should_stop) -> list[dict]:
    """The answers of a batch's ``requests``, in order: the job of /v1/resolve/batch.

    Entries that share a setup (:func:`setup_key`) share its resolver, limits and step settings,
    built when the first of them is met: a bad block is refused naming that entry
    (``requests[i].field``), as resolving one entry after another would. Each entry is still
    stepped on its own (:func:`~service.translate.resolve_state`), so its answer is the one
    /v1/resolve gives for it.
    """
    metrics = app_state.metrics
    time_limit = app_state.settings.resolve_qp_time_limit_seconds
    setups: dict[tuple, StepSetup] = {}
    results = []
    for i, item in enumerate(requests):
        # Checked between items (one item is at most one bounded QP): the pool answers 503 for
        # a deadline or SIGTERM, and drops the work of a client that went away.
        if should_stop():
            raise BatchCancelled(f"stopped before requests[{i}]")
        key = setup_key(item)
        setup = setups.get(key)
        if setup is None:
            setup = setups[key] = step_setup(app_state.robots.get(item.robot), item, f"requests[{i}].", time_limit)
        results.append(_answer(metrics, resolve_state(setup, item), setup.settings.stribeck_velocity))
    return results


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
    results = await state.jobs.run("batch", lambda should_stop: resolve_entries(state, body.requests, should_stop),
                                   request)
    return json_response({"results": results})
