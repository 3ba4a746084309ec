"""Queued runs: POST /v1/simulate/jobs and /v1/compare/jobs (202 + Location), GET and DELETE
/v1/jobs/{id}.

Thin: the bodies are those of /v1/simulate and /v1/compare, checked by the same
:mod:`service.simulation_runs` before a job exists (422 naming the field); the runs happen in the
job queue's driver threads (:mod:`service.job_queue`). Store reads and writes run off the event
loop (FastAPI's thread pool for the plain functions, a worker thread for the submits). With API
keys configured, a job is visible only to the key that created it (404 for any other).
"""

from __future__ import annotations

import anyio
from fastapi import APIRouter, Query, Request
from starlette.responses import Response

from schemas.jobs import JobStatus
from schemas.simulation import CompareRequest, SimulateRequest

from ..body import json_body, parse_body
from ..job_queue import job_status
from ..problems import problem_responses
from ..responses import json_response
from ..security import key_identity
from ..simulation_runs import COMPARE_MAX_POINTS_DESCRIPTION, COMPARE_SERIES_DESCRIPTION, DEFAULT_MAX_POINTS

router = APIRouter(prefix="/v1", tags=["jobs"], responses=problem_responses(400, 401, 404, 413, 415, 422, 429, 503))


def queued_route(router: APIRouter, path: str, model, summary: str):
    """The decorator of a route that queues a body of ``model`` (202 + Location, a
    :class:`JobStatus` body): one shape for every queued route."""
    return router.post(path, status_code=202, response_model=JobStatus, summary=summary,
                       openapi_extra=json_body(model))


async def queued(request: Request, model, submit, *options) -> Response:
    """Validate the body as ``model``, queue it for the request's API key
    (``submit(body, raw_body, *options, owner_key)``, off the event loop) and answer 202 with the
    job's status and its Location."""
    body = await parse_body(request, model)
    raw = await request.body()
    job = await anyio.to_thread.run_sync(submit, body, raw, *options, key_identity(request))
    return _status(request, job, 202)


def _status(request: Request, job, status_code: int = 200) -> Response:
    # Links from the configured public base URL (or relative): never from the request's Host header.
    status = job_status(job, request.app.state.job_queue.base_url)
    headers = {"Location": f"/v1/jobs/{job.id}"} if status_code == 202 else None
    return json_response(status, status_code=status_code, headers=headers)


@queued_route(router, "/simulate/jobs", SimulateRequest,
              "Queue a simulation (the body of /v1/simulate); its result is /v1/simulate's JSON answer")
async def submit_simulate_job(
    request: Request,
    max_points: int = Query(DEFAULT_MAX_POINTS, ge=2, description="As in /v1/simulate: series decimated to about this many samples."),
) -> Response:
    return await queued(request, SimulateRequest, request.app.state.simulation_jobs.submit_simulate, max_points)


@queued_route(router, "/compare/jobs", CompareRequest,
              "Queue a compare (the body of /v1/compare); its result is /v1/compare's JSON answer")
async def submit_compare_job(
    request: Request,
    series: bool = Query(False, description=COMPARE_SERIES_DESCRIPTION),
    max_points: int = Query(DEFAULT_MAX_POINTS, ge=2, description=COMPARE_MAX_POINTS_DESCRIPTION),
) -> Response:
    return await queued(request, CompareRequest, request.app.state.simulation_jobs.submit_compare,
                        max_points if series else None)


@router.get("/jobs/{job_id}", response_model=JobStatus, summary="State, progress 0-1, and the result once done")
def get_job(job_id: str, request: Request) -> Response:
    return _status(request, request.app.state.job_queue.get(job_id, owner_key=key_identity(request)))


@router.delete("/jobs/{job_id}", response_model=JobStatus, summary="Cancel a job (a finished job stays as it is)")
def cancel_job(job_id: str, request: Request) -> Response:
    return _status(request, request.app.state.job_queue.cancel(job_id, owner_key=key_identity(request)))
