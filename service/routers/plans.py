"""POST /v1/plan (and /v1/plan/jobs), GET /v1/plan/{plan_id}: plans of the whole manoeuvre.

Thin: the request is checked and run by :mod:`service.plans` (the planner in the request pool,
the plan stored in the job store); the queued form goes through the job queue like
/v1/simulate/jobs. Store reads and writes run off the event loop.
"""

from __future__ import annotations

import anyio
from fastapi import APIRouter, Request
from starlette.responses import Response

from schemas.plans import PlanRequest, PlanResponse

from ..body import json_body, parse_body
from ..plans import prepare_plan
from ..problems import problem_responses
from ..responses import json_response
from ..security import key_identity
from .jobs import queued, queued_route

router = APIRouter(prefix="/v1", tags=["plans"], responses=problem_responses(400, 401, 413, 415, 422, 429, 503))


@router.post(
    "/plan",
    response_model=PlanResponse,
    summary="Plan the null-space motion of a whole manoeuvre (least time below v_s within the slew and torque bounds)",
    openapi_extra=json_body(PlanRequest),
)
async def plan_manoeuvre(request: Request) -> Response:
    body = await parse_body(request, PlanRequest)
    run = prepare_plan(request.app.state, body)
    planned = await request.app.state.jobs.run("plan", run, request)
    raw = await request.body()
    store = request.app.state.plan_jobs.store
    return json_response(await anyio.to_thread.run_sync(store, raw, planned, key_identity(request)))


@queued_route(router, "/plan/jobs", PlanRequest,
              "Queue a plan (the body of /v1/plan); its result is /v1/plan's answer, also at /v1/plan/{plan_id}")
async def submit_plan_job(request: Request) -> Response:
    return await queued(request, PlanRequest, request.app.state.plan_jobs.submit)


@router.get("/plan/{plan_id}", response_model=PlanResponse, summary="A stored plan (404: no such plan; 409: not done)",
            responses=problem_responses(404, 409))
def get_plan(plan_id: str, request: Request) -> Response:
    return json_response(request.app.state.plan_jobs.get(plan_id, key_identity(request)))
